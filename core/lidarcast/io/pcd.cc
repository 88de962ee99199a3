#include "lidarcast/io/pcd.h"

#include <lzf.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/scalar_field.h"

namespace lidarcast {
namespace {

// Far more than any LiDAR scan (an OS2-128 gives 262,144 points), small enough to allocate.
constexpr uint64_t kMaxPoints = uint64_t{1} << 24;

struct PcdHeader {
  std::vector<std::string> names;
  std::vector<size_t> sizes;
  std::vector<char> types;
  std::vector<size_t> counts;
  uint64_t width = 0, height = 0, points = 0;
  bool has_points = false;
  std::string data;
  size_t data_offset = 0;  // the byte after the DATA line
};

absl::StatusOr<ScalarType> PcdType(char type, size_t size) {
  switch (type) {
    case 'F':
      if (size == 4) return ScalarType::kFloat32;
      if (size == 8) return ScalarType::kFloat64;
      break;
    case 'U':
      if (size == 1) return ScalarType::kUint8;
      if (size == 2) return ScalarType::kUint16;
      if (size == 4) return ScalarType::kUint32;
      if (size == 8) return ScalarType::kUint64;
      break;
    case 'I':
      if (size == 1) return ScalarType::kInt8;
      if (size == 2) return ScalarType::kInt16;
      if (size == 4) return ScalarType::kInt32;
      if (size == 8) return ScalarType::kInt64;
      break;
    default:
      break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("TYPE ", std::string(1, type), " with SIZE ", size, " is not a PCD field type"));
}

absl::StatusOr<uint64_t> Number(absl::string_view key, absl::string_view word) {
  uint64_t v = 0;
  if (!absl::SimpleAtoi(word, &v)) {
    return absl::InvalidArgumentError(absl::StrCat(key, " '", word, "' is not a count"));
  }
  return v;
}

absl::StatusOr<PcdHeader> ParseHeader(absl::string_view bytes) {
  PcdHeader h;
  size_t pos = 0;
  int line_number = 0;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == absl::string_view::npos) end = bytes.size();
    absl::string_view line = absl::StripAsciiWhitespace(bytes.substr(pos, end - pos));
    pos = std::min(bytes.size(), end + 1);
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    const std::vector<absl::string_view> words =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    const absl::string_view key = words[0];
    const auto fail = [&](const absl::Status& why) {
      return absl::InvalidArgumentError(absl::StrCat("line ", line_number, ": ", why.message()));
    };
    const auto counts = [&](std::vector<size_t>* out) -> absl::Status {
      for (size_t i = 1; i < words.size(); ++i) {
        absl::StatusOr<uint64_t> v = Number(key, words[i]);
        if (!v.ok()) return v.status();
        if (*v == 0 || *v > 1024) {
          return absl::InvalidArgumentError(absl::StrCat(key, " ", *v, " is out of range"));
        }
        out->push_back(*v);
      }
      return absl::OkStatus();
    };
    absl::Status st;
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      h.names.clear();
      for (size_t i = 1; i < words.size(); ++i) h.names.emplace_back(words[i]);
    } else if (key == "SIZE") {
      st = counts(&h.sizes);
    } else if (key == "COUNT") {
      st = counts(&h.counts);
    } else if (key == "TYPE") {
      for (size_t i = 1; i < words.size(); ++i) {
        if (words[i].size() != 1) st = absl::InvalidArgumentError("TYPE is F, U or I per field");
        h.types.push_back(words[i][0]);
      }
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (words.size() != 2) st = absl::InvalidArgumentError(absl::StrCat(key, " takes a count"));
      absl::StatusOr<uint64_t> v = st.ok() ? Number(key, words[1]) : st;
      if (!v.ok()) return fail(v.status());
      (key == "WIDTH" ? h.width : key == "HEIGHT" ? h.height : h.points) = *v;
      if (key == "POINTS") h.has_points = true;
    } else if (key == "DATA") {
      if (words.size() != 2) return fail(absl::InvalidArgumentError("DATA takes one word"));
      h.data = std::string(words[1]);
      h.data_offset = pos;
      break;
    } else {
      return fail(absl::InvalidArgumentError(absl::StrCat("unknown header line '", key, "'")));
    }
    if (!st.ok()) return fail(st);
  }
  if (h.data.empty()) return absl::InvalidArgumentError("no DATA line: not a PCD file");
  if (h.names.empty()) return absl::InvalidArgumentError("no FIELDS line");
  if (h.counts.empty()) h.counts.assign(h.names.size(), 1);
  if (h.sizes.size() != h.names.size() || h.types.size() != h.names.size() ||
      h.counts.size() != h.names.size()) {
    return absl::InvalidArgumentError(absl::StrCat("FIELDS names ", h.names.size(),
                                                   " fields, SIZE ", h.sizes.size(), ", TYPE ",
                                                   h.types.size(), ", COUNT ", h.counts.size()));
  }
  if (!h.has_points) h.points = h.width * (h.height == 0 ? 1 : h.height);
  if (h.points > kMaxPoints) {
    return absl::InvalidArgumentError(absl::StrCat("POINTS ", h.points, " is over ", kMaxPoints));
  }
  return h;
}

}  // namespace

absl::StatusOr<PointCloud> ParsePcd(absl::string_view bytes, absl::string_view name) {
  const auto named = [&](const absl::Status& st) {
    return absl::Status(st.code(), absl::StrCat(name, ": ", st.message()));
  };
  absl::StatusOr<PcdHeader> parsed = ParseHeader(bytes);
  if (!parsed.ok()) return named(parsed.status());
  const PcdHeader& h = *parsed;
  std::vector<ScalarField> fields;
  size_t record = 0;
  for (size_t i = 0; i < h.names.size(); ++i) {
    absl::StatusOr<ScalarType> type = PcdType(h.types[i], h.sizes[i]);
    if (!type.ok()) return named(type.status());
    fields.push_back({h.names[i], *type, record, h.counts[i]});
    record += h.sizes[i] * h.counts[i];
  }
  absl::StatusOr<PointRecordDecoder> decoder = PointRecordDecoder::Create(fields, record, false);
  if (!decoder.ok()) return named(decoder.status());
  PointCloud cloud;
  const size_t n = h.points;
  const absl::string_view data = bytes.substr(h.data_offset);
  const auto at = [&](size_t offset, absl::string_view why) {
    return named(
        absl::InvalidArgumentError(absl::StrCat("at byte ", h.data_offset + offset, ": ", why)));
  };
  if (h.data == "ascii") {
    std::vector<uint8_t> buffer(record);
    size_t pos = 0;
    for (size_t p = 0; p < n; ++p) {
      for (const ScalarField& f : fields) {
        for (size_t c = 0; c < f.count; ++c) {
          while (pos < data.size() && std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
          const size_t start = pos;
          while (pos < data.size() && !std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
          const absl::string_view word = data.substr(start, pos - start);
          if (word.empty()) {
            return at(start, absl::StrCat("the file ends in point ", p, " of ", n));
          }
          // Every value goes through a double into the field's slot as its own type.
          double v = 0;
          if (word == "nan" || word == "NaN") {
            v = std::nan("");
          } else if (!absl::SimpleAtod(word, &v)) {
            return at(start, absl::StrCat("'", word, "' is not a number (point ", p, ", field ",
                                          f.name, ")"));
          }
          uint8_t* slot = buffer.data() + f.offset + c * ScalarSize(f.type);
          StoreScalar(v, f.type, slot);
        }
      }
      decoder->Append(buffer.data(), &cloud);
    }
  } else if (h.data == "binary") {
    if (data.size() / record < n) {
      return at(data.size(), absl::StrCat("the file ends after ", data.size() / record, " of ", n,
                                          " points of ", record, " bytes"));
    }
    const auto* base = reinterpret_cast<const uint8_t*>(data.data());
    for (size_t p = 0; p < n; ++p) decoder->Append(base + p * record, &cloud);
  } else if (h.data == "binary_compressed") {
    uint32_t sizes[2];
    if (data.size() < sizeof(sizes)) return at(0, "no compressed and uncompressed sizes");
    std::memcpy(sizes, data.data(), sizeof(sizes));
    const uint32_t compressed = sizes[0], uncompressed = sizes[1];
    if (uncompressed != static_cast<uint64_t>(n) * record) {
      return at(4, absl::StrCat("uncompressed size ", uncompressed, " is not ", n, " points of ",
                                record, " bytes"));
    }
    if (compressed > data.size() - sizeof(sizes)) {
      return at(8, absl::StrCat("compressed size ", compressed, " but ",
                                data.size() - sizeof(sizes), " bytes follow"));
    }
    // PCL stores the fields one after another (all x, then all y, ...).
    std::vector<uint8_t> fields_data(uncompressed);
    if (uncompressed > 0 && lzf_decompress(data.data() + sizeof(sizes), compressed,
                                           fields_data.data(), uncompressed) != uncompressed) {
      return at(8, absl::StrCat("the LZF data (", compressed, " bytes) does not decompress to ",
                                uncompressed, " bytes"));
    }
    std::vector<uint8_t> records(fields_data.size());
    size_t field_start = 0;
    for (const ScalarField& f : fields) {
      const size_t width = ScalarSize(f.type) * f.count;
      for (size_t p = 0; p < n; ++p) {
        std::memcpy(records.data() + p * record + f.offset,
                    fields_data.data() + field_start + p * width, width);
      }
      field_start += n * width;
    }
    for (size_t p = 0; p < n; ++p) decoder->Append(records.data() + p * record, &cloud);
  } else {
    return named(absl::InvalidArgumentError(
        absl::StrCat("DATA ", h.data, ": not ascii, binary or binary_compressed")));
  }
  return cloud;
}

absl::StatusOr<PointCloud> ReadPcd(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::string bytes, ReadFileBytes(path));
  return ParsePcd(bytes, path.string());
}

}  // namespace lidarcast
