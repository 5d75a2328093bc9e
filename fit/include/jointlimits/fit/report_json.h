// The fit report as JSON (`jointlimits fit --report`).
#ifndef JOINTLIMITS_FIT_REPORT_JSON_H_
#define JOINTLIMITS_FIT_REPORT_JSON_H_

#include <string>

#include "jointlimits/fit/fit.h"

namespace jointlimits::fit {

/// One object: `limit_set`, `options`, `clips` (file, frames,
/// frame_time_s), `joints` (per joint: samples, clips, inside fractions,
/// `swing` with the polygon's and the cone's areas in steradians, `twist`
/// with its range or why it has none, `bone` with where its direction came
/// from), `skipped` (joint and reason). Indented, ending in a newline.
std::string FitReportToJson(const FitReport& report, const std::string& name);

}  // namespace jointlimits::fit

#endif  // JOINTLIMITS_FIT_REPORT_JSON_H_
