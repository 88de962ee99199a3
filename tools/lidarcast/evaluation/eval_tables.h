// lidarcast-eval's tables (Markdown) and their JSON: per method and step (the paper's Table 1
// layout), per drive, per driving regime, and per window.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lidarcast/evaluation/eval_drives.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/evaluation/window_evaluator.h"

namespace lidarcast {

double MeanOf(const std::vector<double>& v);
double StdDevOf(const std::vector<double>& v);  // the sample's; 0 below two values

// Each method's mean over the windows' steps (NaN steps left out).
std::map<std::string, double> MeansOver(const std::vector<const WindowRecord*>& windows);

// The model against the better of constant velocity and ray tracing, in percent (+: worse);
// NaN when one of the three is missing.
double AgainstBetterBaseline(const std::map<std::string, double>& means, const std::string& model);

// The header of a table with a row per group: its name, its windows, each method's mean.
std::string GroupTableHeader(const std::string& group, const std::vector<std::string>& methods,
                             bool against_better);

// Writes the methods' Chamfer distance per step into *md; JSON: a row per method.
nlohmann::json AppendMethodTable(const EvalOptions& options, const EvalSetup& setup,
                                 const std::string& split_name, int64_t n,
                                 const std::vector<std::string>& methods,
                                 const std::map<std::string, MethodStats>& stats, std::string* md);

// Per drive: the mean over its windows and steps; JSON: one object per drive.
nlohmann::json AppendDriveTable(const std::vector<EvalDrive>& data,
                                const std::vector<WindowRecord>& records,
                                const std::vector<std::string>& methods, int future,
                                std::string* md);

// Per driving regime (driving_regime.h): each label's windows (a window has three labels) and
// each method's mean over their steps; model: the method compared with the better baseline, or
// empty. JSON: one object per label with its window count.
nlohmann::json AppendRegimeTable(const std::vector<WindowRecord>& records,
                                 const std::vector<std::string>& methods, const std::string& model,
                                 int future, std::string* md);

// windows.json: each window's drive, regime and Chamfer distance per method and step.
nlohmann::json WindowsJson(const std::vector<EvalDrive>& data,
                           const std::vector<WindowRecord>& records);

}  // namespace lidarcast
