#include "lidarcast/io/ply.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/scalar_field.h"

namespace lidarcast {
namespace {

constexpr uint64_t kMaxVertices = uint64_t{1} << 24;

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::optional<ScalarType> list_count;  // a list property: its count's type
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

std::optional<ScalarType> PlyType(absl::string_view word) {
  static const std::pair<const char*, ScalarType> kTypes[] = {
      {"char", ScalarType::kInt8},      {"int8", ScalarType::kInt8},
      {"uchar", ScalarType::kUint8},    {"uint8", ScalarType::kUint8},
      {"short", ScalarType::kInt16},    {"int16", ScalarType::kInt16},
      {"ushort", ScalarType::kUint16},  {"uint16", ScalarType::kUint16},
      {"int", ScalarType::kInt32},      {"int32", ScalarType::kInt32},
      {"uint", ScalarType::kUint32},    {"uint32", ScalarType::kUint32},
      {"float", ScalarType::kFloat32},  {"float32", ScalarType::kFloat32},
      {"double", ScalarType::kFloat64}, {"float64", ScalarType::kFloat64}};
  for (const auto& [name, type] : kTypes) {
    if (word == name) return type;
  }
  return std::nullopt;
}

// Reads the values of a PLY body one at a time, ascii or binary, and says where it is.
class PlyBody {
 public:
  PlyBody(absl::string_view data, size_t base, bool ascii, bool big_endian)
      : data_(data), base_(base), ascii_(ascii), big_endian_(big_endian) {}

  absl::StatusOr<double> Next(ScalarType type) {
    if (ascii_) {
      while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
      const size_t start = pos_;
      while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
      const absl::string_view word = data_.substr(start, pos_ - start);
      double v = 0;
      if (word.empty()) return Fail(start, "the file ends inside the data");
      if (word == "nan" || word == "NaN") return std::nan("");
      if (!absl::SimpleAtod(word, &v)) {
        return Fail(start, absl::StrCat("'", word, "' is not a number"));
      }
      return v;
    }
    const size_t size = ScalarSize(type);
    if (data_.size() - pos_ < size) return Fail(pos_, "the file ends inside the data");
    const double v =
        LoadScalar(reinterpret_cast<const uint8_t*>(data_.data()) + pos_, type, big_endian_);
    pos_ += size;
    return v;
  }
  absl::Status Fail(size_t at, absl::string_view why) const {
    return absl::InvalidArgumentError(absl::StrCat("at byte ", base_ + at, ": ", why));
  }
  size_t position() const { return pos_; }

 private:
  absl::string_view data_;
  size_t base_;
  bool ascii_, big_endian_;
  size_t pos_ = 0;
};

absl::StatusOr<PointCloud> ParsePlyBody(absl::string_view bytes) {
  size_t pos = 0;
  int line_number = 0;
  std::vector<PlyElement> elements;
  std::string format;
  bool ended = false;
  while (pos < bytes.size() && !ended) {
    size_t end = bytes.find('\n', pos);
    if (end == absl::string_view::npos) end = bytes.size();
    const absl::string_view line = absl::StripAsciiWhitespace(bytes.substr(pos, end - pos));
    pos = std::min(bytes.size(), end + 1);
    ++line_number;
    const std::vector<absl::string_view> words =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    const auto fail = [&](absl::string_view why) {
      return absl::InvalidArgumentError(absl::StrCat("line ", line_number, ": ", why));
    };
    if (line_number == 1) {
      if (line != "ply") return absl::InvalidArgumentError("not a PLY file (no 'ply' line)");
      continue;
    }
    if (words.empty() || words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "format") {
      if (words.size() != 3) return fail("format takes a name and a version");
      format = std::string(words[1]);
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") {
        return fail(absl::StrCat("format ", format, " is not a PLY format"));
      }
    } else if (words[0] == "element") {
      uint64_t count = 0;
      if (words.size() != 3 || !absl::SimpleAtoi(words[2], &count)) {
        return fail("element takes a name and a count");
      }
      elements.push_back({std::string(words[1]), count, {}});
    } else if (words[0] == "property") {
      if (elements.empty()) return fail("property before any element");
      PlyProperty p;
      if (words.size() == 5 && words[1] == "list") {
        const std::optional<ScalarType> count = PlyType(words[2]), item = PlyType(words[3]);
        if (!count || !item || IsFloating(*count)) return fail("list property types");
        p = {std::string(words[4]), *item, *count};
      } else if (words.size() == 3) {
        const std::optional<ScalarType> type = PlyType(words[1]);
        if (!type) return fail(absl::StrCat("'", words[1], "' is not a PLY type"));
        p = {std::string(words[2]), *type, std::nullopt};
      } else {
        return fail("property takes a type and a name");
      }
      elements.back().properties.push_back(std::move(p));
    } else if (words[0] == "end_header") {
      ended = true;
    } else {
      return fail(absl::StrCat("unknown header line '", words[0], "'"));
    }
  }
  if (!ended) return absl::InvalidArgumentError("no end_header line");
  if (format.empty()) return absl::InvalidArgumentError("no format line");
  PlyBody body(bytes.substr(pos), pos, format == "ascii", format == "binary_big_endian");
  PointCloud cloud;
  for (const PlyElement& e : elements) {
    if (e.name != "vertex") {  // skipped value by value
      for (uint64_t i = 0; i < e.count; ++i) {
        for (const PlyProperty& p : e.properties) {
          uint64_t items = 1;
          if (p.list_count) {
            LIDARCAST_ASSIGN_OR_RETURN(const double n, body.Next(*p.list_count));
            if (!(n >= 0 && n < 1e9)) return body.Fail(body.position(), "a list's count");
            items = static_cast<uint64_t>(n);
          }
          for (uint64_t k = 0; k < items; ++k)
            LIDARCAST_RETURN_IF_ERROR(body.Next(p.type).status());
        }
      }
      continue;
    }
    if (e.count > kMaxVertices) {
      return absl::InvalidArgumentError(absl::StrCat(e.count, " vertices is over ", kMaxVertices));
    }
    // Each vertex is read into a little-endian record of its properties, then decoded.
    std::vector<ScalarField> fields;
    size_t record = 0;
    for (const PlyProperty& p : e.properties) {
      if (p.list_count) {
        return absl::InvalidArgumentError(
            absl::StrCat("the vertex property '", p.name, "' is a list"));
      }
      fields.push_back({p.name, p.type, record, 1});
      record += ScalarSize(p.type);
    }
    LIDARCAST_ASSIGN_OR_RETURN(const PointRecordDecoder decoder,
                               PointRecordDecoder::Create(fields, record, false));
    std::vector<uint8_t> buffer(record);
    for (uint64_t i = 0; i < e.count; ++i) {
      for (const ScalarField& f : fields) {
        LIDARCAST_ASSIGN_OR_RETURN(const double v, body.Next(f.type));
        StoreScalar(v, f.type, buffer.data() + f.offset);
      }
      decoder.Append(buffer.data(), &cloud);
    }
    return cloud;
  }
  return absl::InvalidArgumentError("no vertex element");
}

}  // namespace

absl::StatusOr<PointCloud> ParsePly(absl::string_view bytes, absl::string_view name) {
  absl::StatusOr<PointCloud> cloud = ParsePlyBody(bytes);
  if (!cloud.ok()) {
    return absl::Status(cloud.status().code(), absl::StrCat(name, ": ", cloud.status().message()));
  }
  return cloud;
}

absl::StatusOr<PointCloud> ReadPly(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::string bytes, ReadFileBytes(path));
  return ParsePly(bytes, path.string());
}

absl::Status WritePly(const std::filesystem::path& path, const PointCloud& cloud) {
  const bool intensity = cloud.has_intensity();
  std::string bytes =
      absl::StrCat("ply\nformat binary_little_endian 1.0\ncomment lidarcast\n", "element vertex ",
                   cloud.size(), "\nproperty float x\nproperty float y\nproperty float z\n",
                   intensity ? "property float intensity\n" : "", "end_header\n");
  const size_t stride = intensity ? 4 : 3;
  const size_t offset = bytes.size();
  bytes.resize(offset + cloud.size() * stride * sizeof(float));
  char* out = bytes.data() + offset;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float record[4] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(),
                             intensity ? cloud.intensity[i] : 0.0f};
    std::memcpy(out + i * stride * sizeof(float), record, stride * sizeof(float));
  }
  return WriteFileBytes(path, bytes);
}

}  // namespace lidarcast
