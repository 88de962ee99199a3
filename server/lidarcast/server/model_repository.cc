#include "lidarcast/server/model_repository.h"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace lidarcast::server {
namespace {

namespace fs = std::filesystem;

bool IsVersionName(const std::string& name, int64_t* version) {
  if (name.empty() || name.size() > 18) return false;
  for (char c : name) {
    if (!absl::ascii_isdigit(static_cast<unsigned char>(c))) return false;
  }
  return absl::SimpleAtoi(name, version) && *version > 0;
}

void ReadBatching(const fs::path& file, RepositoryModel* model) {
  std::ifstream in(file);
  if (!in) return;
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  const auto fail = [&](const std::string& why) {
    model->config_error = absl::StrCat(file.string(), ": ", why);
  };
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  for (const auto& [key, value] : j.items()) {
    if (key != "max_batch_size" && key != "max_queue_delay_us") {
      return fail(
          absl::StrCat("unknown field '", key, "' (max_batch_size and max_queue_delay_us are)"));
    }
    if (!value.is_number_integer()) return fail(absl::StrCat(key, " is not an integer"));
    const int64_t v = value.get<int64_t>();
    if (key == "max_batch_size") {
      if (v < 1 || v > 256) return fail("max_batch_size must be 1 to 256");
      model->batching.max_batch_size = static_cast<int>(v);
    } else {
      if (v < 0 || v > 1000000) return fail("max_queue_delay_us must be 0 to 1,000,000");
      model->batching.max_queue_delay_us = static_cast<int>(v);
    }
  }
}

}  // namespace

absl::StatusOr<VersionPolicy> ParseVersionPolicy(absl::string_view text) {
  VersionPolicy p;
  if (text == "latest") return p;
  if (text == "all") {
    p.kind = VersionPolicy::Kind::kAll;
    return p;
  }
  if (absl::ConsumePrefix(&text, "specific:")) {
    p.kind = VersionPolicy::Kind::kSpecific;
    for (absl::string_view word : absl::StrSplit(text, ',')) {
      int64_t v = 0;
      if (!IsVersionName(std::string(absl::StripAsciiWhitespace(word)), &v)) {
        return absl::InvalidArgumentError(
            absl::StrCat("--version_policy: '", word, "' is not a version number"));
      }
      p.versions.push_back(v);
    }
    return p;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--version_policy is latest, all or specific:N[,M...], not '", text, "'"));
}

absl::StatusOr<std::vector<RepositoryModel>> ScanModelRepository(const fs::path& dir,
                                                                 const VersionPolicy& policy) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return absl::NotFoundError(absl::StrCat("model repository ", dir.string(), ": not a folder"));
  }
  std::vector<RepositoryModel> models;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_directory(ec)) continue;
    RepositoryModel model;
    model.name = entry.path().filename().string();
    if (model.name.empty() || model.name[0] == '.') continue;
    ReadBatching(entry.path() / "config.json", &model);
    for (const auto& version_dir : fs::directory_iterator(entry.path(), ec)) {
      int64_t version = 0;
      if (!version_dir.is_directory(ec) ||
          !IsVersionName(version_dir.path().filename().string(), &version)) {
        continue;
      }
      const fs::path file = version_dir.path() / "model.lcm";
      if (!fs::is_regular_file(file, ec)) continue;
      RepositoryVersion v{model.name, version, file, fs::file_size(file, ec), 0};
      v.modified_ns = static_cast<int64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                               fs::last_write_time(file, ec).time_since_epoch())
                                               .count());
      model.versions.push_back(std::move(v));
    }
    std::sort(model.versions.begin(), model.versions.end(),
              [](const auto& a, const auto& b) { return a.version < b.version; });
    if (policy.kind == VersionPolicy::Kind::kLatest && model.versions.size() > 1) {
      model.versions.erase(model.versions.begin(), model.versions.end() - 1);
    } else if (policy.kind == VersionPolicy::Kind::kSpecific) {
      std::vector<RepositoryVersion> picked;
      for (RepositoryVersion& v : model.versions) {
        if (std::count(policy.versions.begin(), policy.versions.end(), v.version) > 0) {
          picked.push_back(std::move(v));
        }
      }
      model.versions = std::move(picked);
    }
    models.push_back(std::move(model));
  }
  if (ec) return absl::UnavailableError(absl::StrCat(dir.string(), ": ", ec.message()));
  std::sort(models.begin(), models.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  return models;
}

}  // namespace lidarcast::server
