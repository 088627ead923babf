#pragma once
/// @file
/// Which Bullet precision the adapter is built for, and the checks that stop a program from
/// mixing the two at build time.
///
/// The adapter comes in two builds from the same sources: Formations::bullet for Debian's
/// default single-precision Bullet, Formations::bullet_double for bullet-float64
/// (-DBT_USE_DOUBLE_PRECISION). The core (Formations::core) is double precision in both and
/// knows no Bullet: with the single-precision adapter, a body's pose is the core's pose rounded
/// to float (about 8 mm of position 100 km from the origin), while every decision (poses,
/// plans, collision checks, formation state) is taken in double.
///
/// Three checks, each naming the precisions involved:
/// - the imported target of each adapter defines FORMATIONS_BULLET_ADAPTER_SINGLE or
///   FORMATIONS_BULLET_ADAPTER_DOUBLE, and a static_assert below compares it with the btScalar
///   this file is compiled with;
/// - every declaration of the adapter lives in the inline namespace
///   `formations::bullet::single_precision` or `formations::bullet::double_precision`, chosen
///   by `BT_USE_DOUBLE_PRECISION`, so that code compiled for one precision does not link against the
///   other's library even without the imported targets;
/// - the imported target sets FORMATIONS_BULLET_MIXED_SINGLE_LIBRARIES (or _DOUBLE_) when the
///   program also lists the other precision's Bullet libraries in target_link_libraries
///   (cmake/FormationsBullet.cmake), which an `#error` below reports.
#include <LinearMath/btScalar.h>

#if defined(BT_USE_DOUBLE_PRECISION)
/// The inline namespace of the adapter's declarations, by Bullet precision.
#define FORMATIONS_BULLET_PRECISION_NAMESPACE double_precision
#else
/// The inline namespace of the adapter's declarations, by Bullet precision.
#define FORMATIONS_BULLET_PRECISION_NAMESPACE single_precision
#endif

#if defined(FORMATIONS_BULLET_ADAPTER_SINGLE) && defined(FORMATIONS_BULLET_ADAPTER_DOUBLE)
#error "Formations: this program links both Formations::bullet (single precision) and Formations::bullet_double (double precision); link the one that matches your Bullet"
#endif
#if defined(FORMATIONS_BULLET_ADAPTER_SINGLE)
static_assert(sizeof(btScalar) == sizeof(float),
              "Formations::bullet is the single-precision adapter (Debian's default Bullet), but this file is compiled "
              "with double-precision Bullet (BT_USE_DOUBLE_PRECISION, bullet-float64): link Formations::bullet_double "
              "instead, or compile against the default single-precision Bullet");
#endif
#if defined(FORMATIONS_BULLET_ADAPTER_DOUBLE)
static_assert(sizeof(btScalar) == sizeof(double),
              "Formations::bullet_double is the double-precision adapter (bullet-float64, BT_USE_DOUBLE_PRECISION), "
              "but this file is compiled with single-precision Bullet: link Formations::bullet instead, or compile "
              "against bullet-float64 with -DBT_USE_DOUBLE_PRECISION");
#endif
#if defined(FORMATIONS_BULLET_MIXED_SINGLE_LIBRARIES)
#error "Formations::bullet_double is the double-precision adapter (bullet-float64), but this target also links Debian's single-precision Bullet libraries (LinearMath, BulletCollision, BulletDynamics, ... without -float64, as find_package(Bullet) gives them): link Formations::bullet with those, or drop them (Formations::bullet_double brings its own Bullet)"
#endif
#if defined(FORMATIONS_BULLET_MIXED_DOUBLE_LIBRARIES)
#error "Formations::bullet is the single-precision adapter (Debian's default Bullet), but this target also links the double-precision Bullet libraries (*-float64, bullet-float64): link Formations::bullet_double with those, or drop them (Formations::bullet brings its own Bullet)"
#endif

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
/// The Bullet precision the adapter in this translation unit is compiled for.
enum class Precision { kSingle, kDouble };
/// This translation unit's Bullet precision (that of btScalar).
constexpr Precision kPrecision = sizeof(btScalar) == sizeof(double) ? Precision::kDouble : Precision::kSingle;
}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
