#include "lidarcast/network/model_file.h"

#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/serialization/import_read.h>

#include <algorithm>
#include <cstring>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/network/pickle_bounds.h"
#include "lidarcast/network/zip_directory.h"

namespace lidarcast {
namespace {

constexpr char kFormat[] = "lidarcast-model";

// torch::pickle_load's in-memory reader copies whatever range the zip reader asks for, so a zip
// whose directory points past the end of the file reads past the buffer (found by
// tests/fuzz/model_file_fuzzer under ASAN, LibTorch 1.13). This one clamps to the bytes there are.
class BoundedBytesReader final : public caffe2::serialize::ReadAdapterInterface {
 public:
  explicit BoundedBytesReader(std::string bytes) : bytes_(std::move(bytes)) {}
  size_t size() const override { return bytes_.size(); }
  size_t read(uint64_t pos, void* buf, size_t n, const char* /*what*/) const override {
    if (pos >= bytes_.size()) return 0;
    n = std::min<size_t>(n, bytes_.size() - pos);
    std::memcpy(buf, bytes_.data() + pos, n);
    return n;
  }

 private:
  const std::string bytes_;
};

absl::StatusOr<c10::IValue> Unpickle(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(path));
  // LibTorch allocates the sizes a file declares before reading them: each record's, and each
  // string's in the pickle (out of memory on a file that declares terabytes; found by
  // tests/fuzz/model_file_fuzzer).
  absl::StatusOr<std::vector<internal::ZipRecord>> records = internal::ReadZipDirectory(bytes);
  if (!records.ok()) {
    return absl::DataLossError(absl::StrCat(path.string(), ": ", records.status().message()));
  }
  for (const internal::ZipRecord& record : *records) {
    if (!record.stored || !absl::EndsWith(record.name, ".pkl")) continue;
    const absl::string_view pickle =
        absl::string_view(bytes).substr(record.data_offset, record.size);
    if (absl::Status s = internal::CheckPickleBounds(pickle); !s.ok()) {
      return absl::DataLossError(absl::StrCat(path.string(), ": ", record.name, ": ", s.message()));
    }
  }
  std::string why;
  try {
    // What torch::pickle_load does, over the bounded reader.
    caffe2::serialize::PyTorchStreamReader reader(
        std::make_shared<BoundedBytesReader>(std::move(bytes)));
    return torch::jit::readArchiveAndTensors("data", "", "", c10::nullopt, c10::nullopt,
                                             c10::nullopt, reader);
  } catch (const c10::Error& e) {
    why = e.what_without_backtrace();
  } catch (const std::exception& e) {
    why = e.what();
  }
  return absl::DataLossError(absl::StrCat(
      path.string(), ": LibTorch cannot read this file (", why,
      "). Files holding Python objects (an OrderedDict, a Lightning checkpoint) must first go "
      "through tools/convert_checkpoint.py"));
}

// The file's top-level dict, checked to be a lidarcast model of this format version.
absl::StatusOr<c10::Dict<c10::IValue, c10::IValue>> ModelDict(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(c10::IValue value, Unpickle(path));
  const std::string where = path.string();
  if (!value.isGenericDict())
    return absl::InvalidArgumentError(absl::StrCat(where, ": not a lidarcast model file"));
  c10::Dict<c10::IValue, c10::IValue> dict = value.toGenericDict();
  if (!dict.contains("format") || !dict.at("format").isString() ||
      dict.at("format").toStringRef() != kFormat) {
    return absl::InvalidArgumentError(absl::StrCat(where, ": not a lidarcast model file"));
  }
  const int64_t version = dict.contains("format_version") && dict.at("format_version").isInt()
                              ? dict.at("format_version").toInt()
                              : -1;
  if (version != kModelFormatVersion) {
    return absl::FailedPreconditionError(absl::StrCat(
        where, ": written in model format version ", version, "; this lidarcast reads version ",
        kModelFormatVersion,
        version > kModelFormatVersion ? " (the file is newer: upgrade lidarcast)" : ""));
  }
  if (!dict.contains("metadata") || !dict.at("metadata").isString() ||
      !dict.contains("state_dict") || !dict.at("state_dict").isGenericDict()) {
    return absl::DataLossError(absl::StrCat(where, ": model file lacks metadata or weights"));
  }
  return dict;
}

absl::StatusOr<StateDict> TensorDict(const c10::IValue& value, const std::string& where,
                                     absl::string_view prefix) {
  StateDict out;
  for (const auto& item : value.toGenericDict()) {
    if (!item.key().isString() || !item.value().isTensor()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": entries must map names to tensors"));
    }
    std::string name = item.key().toStringRef();
    if (!prefix.empty() && absl::StartsWith(name, prefix)) name = name.substr(prefix.size());
    out[name] = item.value().toTensor();
  }
  return out;
}

}  // namespace

StateDict GetStateDict(TCNet& net) {
  StateDict out;
  for (const auto& item : net->named_parameters()) out[item.key()] = item.value();
  for (const auto& item : net->named_buffers()) out[item.key()] = item.value();
  return out;
}

absl::Status SetStateDict(TCNet& net, const StateDict& dict) {
  StateDict own = GetStateDict(net);
  std::vector<std::string> missing, unexpected, mismatched;
  for (const auto& [name, tensor] : own) {
    auto it = dict.find(name);
    if (it == dict.end()) {
      missing.push_back(name);
    } else if (it->second.sizes() != tensor.sizes()) {
      mismatched.push_back(absl::StrCat(name, " (file ", absl::StrJoin(it->second.sizes(), "x"),
                                        ", network ", absl::StrJoin(tensor.sizes(), "x"), ")"));
    }
  }
  for (const auto& [name, tensor] : dict) {
    if (!own.count(name)) unexpected.push_back(name);
  }
  if (!missing.empty() || !unexpected.empty() || !mismatched.empty()) {
    auto first = [](const std::vector<std::string>& v) {
      std::vector<std::string> head(v.begin(), v.begin() + std::min<size_t>(v.size(), 4));
      return absl::StrCat(absl::StrJoin(head, ", "), v.size() > 4 ? ", ..." : "");
    };
    std::string why = "the weights do not fit this architecture:";
    if (!missing.empty())
      absl::StrAppend(&why, " missing ", missing.size(), " (", first(missing), ");");
    if (!unexpected.empty())
      absl::StrAppend(&why, " unexpected ", unexpected.size(), " (", first(unexpected), ");");
    if (!mismatched.empty())
      absl::StrAppend(&why, " wrong shape ", mismatched.size(), " (", first(mismatched), ")");
    return absl::InvalidArgumentError(why);
  }
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : own) tensor.copy_(dict.at(name));
  return absl::OkStatus();
}

absl::Status SaveModel(const std::filesystem::path& path, const ModelMetadata& metadata,
                       TCNet& net) {
  LIDARCAST_RETURN_IF_ERROR(CheckConsistent(metadata));
  if (NetworkConfigToJson(net->config()) != NetworkConfigToJson(metadata.network)) {
    return absl::InvalidArgumentError("the metadata's network config is not the network's");
  }
  c10::Dict<std::string, torch::Tensor> weights;
  for (const auto& [name, tensor] : GetStateDict(net))
    weights.insert(name, tensor.detach().cpu().contiguous());
  c10::impl::GenericDict file(c10::StringType::get(), c10::AnyType::get());
  file.insert("format", kFormat);
  file.insert("format_version", static_cast<int64_t>(kModelFormatVersion));
  file.insert("metadata", ModelMetadataToJson(metadata));
  file.insert("state_dict", weights);
  std::vector<char> bytes;
  try {
    bytes = torch::pickle_save(file);
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("saving the model: ", e.what_without_backtrace()));
  }
  return WriteFileBytes(path, absl::string_view(bytes.data(), bytes.size()));
}

absl::StatusOr<ModelMetadata> ReadModelMetadata(const std::filesystem::path& path) {
  absl::StatusOr<c10::Dict<c10::IValue, c10::IValue>> dict = ModelDict(path);
  if (!dict.ok()) return dict.status();
  return ModelMetadataFromJson(dict->at("metadata").toStringRef(), path.string());
}

absl::StatusOr<LoadedModel> LoadModel(const std::filesystem::path& path) {
  absl::StatusOr<c10::Dict<c10::IValue, c10::IValue>> dict = ModelDict(path);
  if (!dict.ok()) return dict.status();
  LoadedModel model;
  absl::StatusOr<ModelMetadata> metadata =
      ModelMetadataFromJson(dict->at("metadata").toStringRef(), path.string());
  if (!metadata.ok()) return metadata.status();
  model.metadata = *metadata;
  if (absl::Status s = CheckConsistent(model.metadata); !s.ok()) {
    return absl::Status(s.code(), absl::StrCat(path.string(), ": ", s.message()));
  }
  LIDARCAST_ASSIGN_OR_RETURN(StateDict weights,
                             TensorDict(dict->at("state_dict"), path.string(), ""));
  model.net = TCNet(model.metadata.network);
  if (absl::Status s = SetStateDict(model.net, weights); !s.ok()) {
    return absl::Status(s.code(), absl::StrCat(path.string(), ": ", s.message()));
  }
  model.net->eval();
  return model;
}

absl::StatusOr<StateDict> ReadTorchStateDict(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(c10::IValue value, Unpickle(path));
  if (!value.isGenericDict()) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), ": expected a dict of tensors"));
  }
  c10::Dict<c10::IValue, c10::IValue> dict = value.toGenericDict();
  if (dict.contains("state_dict") && dict.at("state_dict").isGenericDict()) {
    return TensorDict(dict.at("state_dict"), path.string(), "model.");
  }
  return TensorDict(value, path.string(), "model.");
}

}  // namespace lidarcast
