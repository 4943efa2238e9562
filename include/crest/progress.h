// Progress reporting for long stages (kNN, estimation, linking). The library never prints;
// the CLI turns these calls into a progress bar on a terminal.
#pragma once

#include <functional>

namespace crest {

/// Called from the calling thread only (never from inside a parallel region) with the stage
/// name and the fraction done in [0, 1]. Cheap to call a few hundred times per stage.
using ProgressCallback = std::function<void(const char* stage, double fraction)>;

}  // namespace crest
