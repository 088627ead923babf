#pragma once
/// @file
/// An order in which to add many bodies to a Bullet world so that its dbvt broadphase stays
/// shallow, and the bodies stay near their neighbours in memory.
#include <formations/bullet/precision.h>

#include <cstddef>
#include <vector>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {

/// The indices 0 … n − 1 in the order FormationAction adds its n bodies: every 64th index in
/// bit-reversed order (a balanced skeleton of the broadphase tree), then the rest in index
/// order. btDbvt::insert puts each new leaf beside the nearest one and never rebalances, so
/// bodies added in the order of a grid's rows chain into a tree about a row deep, and adding
/// them is quadratic (hours for 1 000 000). Bit-reversed throughout, the tree is balanced, but
/// Bullet walks bodies in the order they were added, then far apart in memory (1.8× slower
/// steps). This order gives a tree about log2(n / 64) + 64 deep (81 at 1 000 000) and keeps
/// most bodies in their given order. Use it for the bodies of a large layout of one's own.
std::vector<std::size_t> insertionOrder(std::size_t n);

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
