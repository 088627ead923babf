#include <formations/bullet/insertion_order.h>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {

std::vector<std::size_t> insertionOrder(std::size_t n) {
  constexpr std::size_t kRun = 64;
  const std::size_t runs = (n + kRun - 1) / kRun;
  std::vector<std::size_t> order;
  order.reserve(n);
  int bits = 0;
  while ((std::size_t{1} << bits) < runs) ++bits;
  for (std::size_t k = 0; k < (std::size_t{1} << bits); ++k) {
    std::size_t r = 0;
    for (int j = 0; j < bits; ++j)
      if ((k >> j) & 1U) r |= std::size_t{1} << (bits - 1 - j);
    if (r < runs) order.push_back(r * kRun);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (i % kRun != 0) order.push_back(i);
  return order;
}

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
