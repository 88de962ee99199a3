#include "lidarcast/io/npy.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "lidarcast/base/file_util.h"

namespace lidarcast {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;

absl::Status Malformed(const std::filesystem::path& path, absl::string_view why) {
  return absl::DataLossError(absl::StrCat(path.string(), ": not a supported .npy file: ", why));
}

// The value text of 'key' in the header dict, e.g. "'<f4'" or "(64, 2048)".
absl::StatusOr<absl::string_view> DictValue(absl::string_view header, absl::string_view key) {
  const std::string quoted = absl::StrCat("'", key, "'");
  size_t pos = header.find(quoted);
  if (pos == absl::string_view::npos) return absl::NotFoundError(key);
  pos = header.find(':', pos + quoted.size());
  if (pos == absl::string_view::npos) return absl::NotFoundError(key);
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + 1));
  size_t end = 0;
  if (!rest.empty() && rest[0] == '(') {
    end = rest.find(')');
    if (end == absl::string_view::npos) return absl::NotFoundError(key);
    return rest.substr(0, end + 1);
  }
  end = rest.find_first_of(",}");
  return absl::StripTrailingAsciiWhitespace(rest.substr(0, end));
}

absl::StatusOr<std::vector<int64_t>> ParseShape(absl::string_view tuple) {
  tuple = absl::StripPrefix(absl::StripSuffix(tuple, ")"), "(");
  std::vector<int64_t> shape;
  for (absl::string_view dim : absl::StrSplit(tuple, ',', absl::SkipWhitespace())) {
    int64_t v = 0;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(dim), &v) || v < 0) {
      return absl::InvalidArgumentError(absl::StrCat("bad dimension '", dim, "'"));
    }
    shape.push_back(v);
  }
  return shape;
}

int64_t Product(absl::Span<const int64_t> shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string Header(absl::string_view descr, absl::Span<const int64_t> shape) {
  std::string dims = absl::StrJoin(shape, ", ");
  if (shape.size() == 1) dims += ",";
  std::string dict =
      absl::StrCat("{'descr': '", descr, "', 'fortran_order': False, 'shape': (", dims, "), }");
  // Version 1.0: magic, version, uint16 length; the whole header padded to 64 bytes with '\n' last.
  const size_t unpadded = kMagicSize + 4 + dict.size() + 1;
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict.push_back('\n');
  std::string out(kMagic, kMagicSize);
  out.push_back('\x01');
  out.push_back('\x00');
  const uint16_t len = static_cast<uint16_t>(dict.size());
  out.push_back(static_cast<char>(len & 0xff));
  out.push_back(static_cast<char>(len >> 8));
  return out + dict;
}

template <typename T>
absl::Status Write(const std::filesystem::path& path, absl::string_view descr,
                   absl::Span<const int64_t> shape, absl::Span<const T> data) {
  if (Product(shape) != static_cast<int64_t>(data.size())) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), ": shape (",
                                                   absl::StrJoin(shape, ", "), ") does not hold ",
                                                   data.size(), " values"));
  }
  std::string bytes = Header(descr, shape);
  const size_t offset = bytes.size();
  bytes.resize(offset + data.size() * sizeof(T));
  if (!data.empty()) std::memcpy(bytes.data() + offset, data.data(), data.size() * sizeof(T));
  return WriteFileBytes(path, bytes);
}

}  // namespace

int64_t NpyArray::element_count() const { return Product(shape); }

absl::StatusOr<NpyArray> ReadNpy(const std::filesystem::path& path) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  const std::string& b = *bytes;
  if (b.size() < kMagicSize + 4 || b.compare(0, kMagicSize, kMagic, kMagicSize) != 0) {
    return Malformed(path, "missing the \\x93NUMPY magic");
  }
  const int major = static_cast<unsigned char>(b[6]);
  size_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) return Malformed(path, "truncated header");
    for (int i = 0; i < 4; ++i)
      header_len |= static_cast<size_t>(static_cast<unsigned char>(b[8 + i])) << (8 * i);
    header_start = 12;
  } else {
    return Malformed(path, absl::StrCat("format version ", major, " is unknown"));
  }
  if (header_start + header_len > b.size()) return Malformed(path, "truncated header");
  const absl::string_view header(b.data() + header_start, header_len);

  absl::StatusOr<absl::string_view> descr = DictValue(header, "descr");
  absl::StatusOr<absl::string_view> fortran = DictValue(header, "fortran_order");
  absl::StatusOr<absl::string_view> shape_text = DictValue(header, "shape");
  if (!descr.ok() || !fortran.ok() || !shape_text.ok()) {
    return Malformed(path, "header lacks descr, fortran_order or shape");
  }
  if (*fortran != "False") return Malformed(path, "Fortran order is not supported, save C order");
  NpyArray array;
  size_t item = 4;
  if (*descr == "'<f4'") {
    array.dtype = NpyDtype::kFloat32;
  } else if (*descr == "'<i4'") {
    array.dtype = NpyDtype::kInt32;
  } else {
    return Malformed(path, absl::StrCat("dtype ", *descr, " is not '<f4' or '<i4'"));
  }
  absl::StatusOr<std::vector<int64_t>> shape = ParseShape(*shape_text);
  if (!shape.ok()) return Malformed(path, shape.status().message());
  // The element count, checked against the file's size dimension by dimension so that a forged
  // shape cannot overflow the product into a size that matches.
  const size_t max_count = (b.size() - std::min(b.size(), header_start + header_len)) / item;
  size_t checked_count = 1;
  if (std::find(shape->begin(), shape->end(), 0) != shape->end()) {
    checked_count = 0;
  } else {
    for (int64_t d : *shape) {  // ParseShape refuses negative dimensions
      if (checked_count > max_count / static_cast<size_t>(d)) {
        return Malformed(path,
                         absl::StrCat("shape ", *shape_text, " needs more data bytes than the ",
                                      max_count * item, " the file has"));
      }
      checked_count *= static_cast<size_t>(d);
    }
  }
  array.shape = std::move(*shape);
  const size_t count = checked_count;
  const size_t data_start = header_start + header_len;
  if (b.size() - data_start != count * item) {
    return Malformed(path, absl::StrCat("shape needs ", count * item, " data bytes, file has ",
                                        b.size() - data_start));
  }
  if (array.dtype == NpyDtype::kFloat32) {
    array.f32.resize(count);
    if (count > 0) std::memcpy(array.f32.data(), b.data() + data_start, count * item);
  } else {
    array.i32.resize(count);
    if (count > 0) std::memcpy(array.i32.data(), b.data() + data_start, count * item);
  }
  return array;
}

absl::Status WriteNpy(const std::filesystem::path& path, absl::Span<const int64_t> shape,
                      absl::Span<const float> data) {
  return Write(path, "<f4", shape, data);
}

absl::Status WriteNpy(const std::filesystem::path& path, absl::Span<const int64_t> shape,
                      absl::Span<const int32_t> data) {
  return Write(path, "<i4", shape, data);
}

}  // namespace lidarcast
