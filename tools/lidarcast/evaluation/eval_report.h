// What lidarcast-eval writes: table.md (printed too), eval.json, windows.json and the box plot.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "lidarcast/evaluation/eval_drives.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/evaluation/window_evaluator.h"
#include "lidarcast/predict/predictor.h"
#include "lidarcast/viz/rgb_image.h"

namespace lidarcast {

// The methods' Chamfer distances per step as box plots (whiskers: min and max, orange: median).
RgbImage ChamferBoxPlot(const std::vector<std::string>& methods,
                        const std::map<std::string, MethodStats>& stats, int steps);

// table.md, windows.json and eval.json in options.out_dir; the table printed to stdout.
absl::Status WriteEvalReport(const EvalOptions& options, const EvalSetup& setup,
                             const EvalDrives& drives, const std::vector<std::string>& methods,
                             const Predictor* model_prior, int64_t n, const EvalResults& results);

}  // namespace lidarcast
