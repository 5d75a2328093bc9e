// The NEAREST projection's search for the closest allowed swing direction.
#ifndef JOINTLIMITS_CORE_SRC_NEAREST_H_
#define JOINTLIMITS_CORE_SRC_NEAREST_H_

#include <cstdint>

#include "compiled_data.h"

namespace jointlimits::internal {

/// For a swing direction `a` (a', not necessarily unit) outside joint `j`'s
/// swing limit, writes to `c` the unit direction of the allowed region that
/// is geodesically closest to it. `c` holds the radial clamp point on entry
/// (used where the search has nothing better).
///  - polygon: the closest point of the boundary, the best of every edge's
///    great-circle projection a - (a . n) n that falls inside its minor arc,
///    and every vertex (exact, O(vertices));
///  - ellipse: the boundary point B(beta) = exp-map of (a cos beta, b sin beta)
///    maximizing a . B, by 256 samples and a golden-section refinement.
void NearestAllowedDirection(const CompiledData& cd, int32_t j,
                             const float a[3], float c[3]);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_NEAREST_H_
