#include "lidarcast/model/model_metadata.h"

#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

// A provenance field of the wrong type is an error, not an exception from the JSON library.
template <typename T>
absl::Status ReadField(const nlohmann::json& object, const char* key, T* out) {
  if (!object.contains(key)) return absl::OkStatus();
  const nlohmann::json& value = object.at(key);
  if constexpr (std::is_same_v<T, std::string>) {
    if (!value.is_string())
      return absl::InvalidArgumentError(absl::StrCat(key, " is not a string"));
    *out = value.get<std::string>();
  } else {
    if (!value.is_number_integer() || value.get<int64_t>() < 0 ||
        value.get<int64_t>() > std::numeric_limits<int>::max()) {
      return absl::InvalidArgumentError(absl::StrCat(key, " is not a count"));
    }
    *out = static_cast<int>(value.get<int64_t>());
  }
  return absl::OkStatus();
}

}  // namespace

std::string ModelMetadataToJson(const ModelMetadata& m) {
  nlohmann::json j = {{"network", nlohmann::json::parse(NetworkConfigToJson(m.network))},
                      {"sensor", nlohmann::json::parse(SensorConfigToJson(m.sensor))},
                      {"provenance",
                       {{"data", m.provenance.data},
                        {"epochs", m.provenance.epochs},
                        {"losses", m.provenance.losses},
                        {"code_version", m.provenance.code_version},
                        {"notes", m.provenance.notes}}}};
  if (m.fusion) j["fusion"] = nlohmann::json::parse(FusionSelectorToJson(*m.fusion));
  return j.dump();
}

absl::StatusOr<ModelMetadata> ModelMetadataFromJson(absl::string_view text,
                                                    absl::string_view where) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("network") || !j.contains("sensor")) {
    return absl::DataLossError(absl::StrCat(where, ": metadata is not valid"));
  }
  ModelMetadata m;
  absl::StatusOr<NetworkConfig> network = NetworkConfigFromJson(j["network"].dump());
  if (!network.ok())
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", network.status().message()));
  m.network = *network;
  absl::StatusOr<SensorConfig> sensor = SensorConfigFromJson(j["sensor"].dump());
  if (!sensor.ok())
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", sensor.status().message()));
  m.sensor = *sensor;
  if (j.contains("provenance")) {
    const nlohmann::json& p = j["provenance"];
    absl::Status s = p.is_object() ? absl::OkStatus()
                                   : absl::InvalidArgumentError("provenance is not an object");
    if (s.ok()) s = ReadField(p, "data", &m.provenance.data);
    if (s.ok()) s = ReadField(p, "epochs", &m.provenance.epochs);
    if (s.ok()) s = ReadField(p, "losses", &m.provenance.losses);
    if (s.ok()) s = ReadField(p, "code_version", &m.provenance.code_version);
    if (s.ok()) s = ReadField(p, "notes", &m.provenance.notes);
    if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", s.message()));
  }
  if (j.contains("fusion")) {
    absl::StatusOr<FusionSelector> fusion = FusionSelectorFromJson(j["fusion"].dump());
    if (!fusion.ok())
      return absl::InvalidArgumentError(absl::StrCat(where, ": ", fusion.status().message()));
    m.fusion = *std::move(fusion);
  }
  return m;
}

absl::Status CheckConsistent(const ModelMetadata& m) {
  LIDARCAST_RETURN_IF_ERROR(m.network.Validate());
  LIDARCAST_RETURN_IF_ERROR(m.sensor.Validate());
  if (m.network.height != m.sensor.height || m.network.width != m.sensor.width) {
    return absl::InvalidArgumentError(
        absl::StrCat("the network expects ", m.network.height, " x ", m.network.width,
                     " range images but the sensor '", m.sensor.name, "' gives ", m.sensor.height,
                     " x ", m.sensor.width));
  }
  const bool fusion_prior = m.network.prior == PriorKind::kFusion;
  if (fusion_prior != m.fusion.has_value()) {
    return absl::InvalidArgumentError(
        fusion_prior ? "a fusion model needs its selector (\"fusion\")"
                     : "a selector (\"fusion\") belongs to fusion models only");
  }
  if (m.fusion) LIDARCAST_RETURN_IF_ERROR(m.fusion->Validate());
  return absl::OkStatus();
}

}  // namespace lidarcast
