// The one rule for a `threads` parameter: <= 0 means OpenMP's default. Results never depend on
// the count; only the speed does.
#pragma once

#include <omp.h>

namespace crest::detail {

inline int resolveThreads(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

}  // namespace crest::detail
