#include "lidarcast/network/zip_directory.h"

#include <cstdint>
#include <optional>

#include "absl/strings/str_cat.h"

namespace lidarcast::internal {
namespace {

constexpr uint32_t kEndOfDirectory = 0x06054b50;
constexpr uint32_t kZip64EndOfDirectory = 0x06064b50;
constexpr uint32_t kZip64Locator = 0x07064b50;
constexpr uint32_t kDirectoryEntry = 0x02014b50;
constexpr uint32_t kLocalHeader = 0x04034b50;
constexpr size_t kLocalHeaderSize = 30;
constexpr uint16_t kZip64Extra = 0x0001;
constexpr size_t kEndOfDirectorySize = 22;
constexpr size_t kDirectoryEntrySize = 46;

// Little-endian field of `n` bytes at `at`, or nothing when it lies past the end.
std::optional<uint64_t> Field(absl::string_view bytes, uint64_t at, int n) {
  if (at > bytes.size() || bytes.size() - at < static_cast<uint64_t>(n)) return std::nullopt;
  uint64_t value = 0;
  for (int i = n - 1; i >= 0; --i) value = (value << 8) | static_cast<uint8_t>(bytes[at + i]);
  return value;
}

absl::Status Bad(absl::string_view why) {
  return absl::DataLossError(absl::StrCat("not a readable zip archive: ", why));
}

}  // namespace

absl::StatusOr<std::vector<ZipRecord>> ReadZipDirectory(absl::string_view zip) {
  if (zip.size() < kEndOfDirectorySize) return Bad("too short");
  // The end-of-directory record sits at most 64 KiB of comment before the end.
  std::optional<uint64_t> end;
  const uint64_t lowest =
      zip.size() > kEndOfDirectorySize + 0xffff ? zip.size() - kEndOfDirectorySize - 0xffff : 0;
  for (uint64_t at = zip.size() - kEndOfDirectorySize + 1; at-- > lowest;) {
    if (Field(zip, at, 4) == kEndOfDirectory) {
      end = at;
      break;
    }
  }
  if (!end) return Bad("no end-of-directory record");
  uint64_t entries = *Field(zip, *end + 10, 2);
  uint64_t directory = *Field(zip, *end + 16, 4);
  if (entries == 0xffff || directory == 0xffffffff) {
    if (*end < 20 || Field(zip, *end - 20, 4) != kZip64Locator) return Bad("no zip64 locator");
    const std::optional<uint64_t> end64 = Field(zip, *end - 20 + 8, 8);
    if (!end64 || Field(zip, *end64, 4) != kZip64EndOfDirectory) {
      return Bad("no zip64 end-of-directory record");
    }
    const std::optional<uint64_t> entries64 = Field(zip, *end64 + 32, 8);
    const std::optional<uint64_t> directory64 = Field(zip, *end64 + 48, 8);
    if (!entries64 || !directory64) return Bad("zip64 end-of-directory record cut short");
    entries = *entries64;
    directory = *directory64;
  }
  std::vector<ZipRecord> records;
  uint64_t at = directory;
  for (uint64_t i = 0; i < entries; ++i) {
    if (Field(zip, at, 4) != kDirectoryEntry || !Field(zip, at, kDirectoryEntrySize)) {
      return Bad(absl::StrCat("directory entry ", i, " of ", entries, " is not there"));
    }
    uint64_t uncompressed = *Field(zip, at + 24, 4);
    uint64_t compressed = *Field(zip, at + 20, 4);
    uint64_t local_header = *Field(zip, at + 42, 4);
    const uint64_t method = *Field(zip, at + 10, 2);
    const uint64_t name_length = *Field(zip, at + 28, 2);
    const uint64_t extra_length = *Field(zip, at + 30, 2);
    const uint64_t comment_length = *Field(zip, at + 32, 2);
    // A zip64 extra field holds, in this order, each of these that the entry marks 0xffffffff.
    uint64_t extra = at + kDirectoryEntrySize + name_length;
    const uint64_t extra_end = extra + extra_length;
    while (extra + 4 <= extra_end) {
      const std::optional<uint64_t> id = Field(zip, extra, 2);
      const std::optional<uint64_t> length = Field(zip, extra + 2, 2);
      if (!id || !length) break;
      if (*id == kZip64Extra) {
        uint64_t field = extra + 4;
        for (uint64_t* value : {&uncompressed, &compressed, &local_header}) {
          if (*value != 0xffffffff) continue;
          const std::optional<uint64_t> wide = Field(zip, field, 8);
          if (!wide || field + 8 > extra + 4 + *length) return Bad("zip64 extra field cut short");
          *value = *wide;
          field += 8;
        }
      }
      extra += 4 + *length;
    }
    if (uncompressed > zip.size() || compressed > zip.size() || local_header >= zip.size()) {
      return Bad(absl::StrCat("record ", i, " declares ", uncompressed, " bytes at offset ",
                              local_header, " in an archive of ", zip.size()));
    }
    const std::optional<uint64_t> local_name = Field(zip, local_header + 26, 2);
    const std::optional<uint64_t> local_extra = Field(zip, local_header + 28, 2);
    if (Field(zip, local_header, 4) != kLocalHeader || !local_name || !local_extra) {
      return Bad(absl::StrCat("record ", i, " has no local header"));
    }
    ZipRecord record;
    record.name = std::string(
        zip.substr(std::min<uint64_t>(at + kDirectoryEntrySize, zip.size()), name_length));
    record.data_offset = local_header + kLocalHeaderSize + *local_name + *local_extra;
    record.size = uncompressed;
    record.stored = method == 0;
    if (record.data_offset > zip.size() ||
        (record.stored && record.size > zip.size() - record.data_offset)) {
      return Bad(absl::StrCat("record ", i, " runs past the end of the archive"));
    }
    records.push_back(std::move(record));
    at = extra_end + comment_length;
  }
  return records;
}

}  // namespace lidarcast::internal
