// Precomputation of the evaluation tables (compile once, evaluate often).
#ifndef JOINTLIMITS_CORE_SRC_COMPILE_H_
#define JOINTLIMITS_CORE_SRC_COMPILE_H_

#include <memory>

#include "compiled_data.h"
#include "jointlimits/core/limit_spec.h"

namespace jointlimits::internal {

/// Builds the tables of a limit set that ValidateSet accepted. The sector
/// bins of each polygon double from 64 until no bin holds more than one
/// vertex (up to 65536 bins); the kernel then needs one cross-product test to
/// pick the edge, or `max_walk` tests in the rare set that needs more.
std::unique_ptr<CompiledData> BuildTables(const LimitSetSpec& spec);

}  // namespace jointlimits::internal

#endif  // JOINTLIMITS_CORE_SRC_COMPILE_H_
