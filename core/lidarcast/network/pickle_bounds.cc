#include "lidarcast/network/pickle_bounds.h"

#include <cstdint>

#include "absl/strings/str_cat.h"

namespace lidarcast::internal {
namespace {

uint64_t LittleEndian(absl::string_view bytes, size_t at, int n) {
  uint64_t value = 0;
  for (int i = n - 1; i >= 0; --i) value = (value << 8) | static_cast<uint8_t>(bytes[at + i]);
  return value;
}

}  // namespace

absl::Status CheckPickleBounds(absl::string_view pickle) {
  const size_t size = pickle.size();
  size_t at = 0;
  const auto bad = [&](absl::string_view what) {
    return absl::DataLossError(absl::StrCat("the pickle's ", what, " at byte ", at,
                                            " does not fit in its ", size, " bytes"));
  };
  while (at < size) {
    const auto op = static_cast<uint8_t>(pickle[at++]);
    int fixed = 0;         // bytes of a fixed-size argument
    int length_bytes = 0;  // bytes of the length of a length-prefixed argument
    int memo_bytes = 0;    // bytes of a memo index
    int lines = 0;         // newline-terminated arguments
    switch (op) {
      case '.':  // STOP
        return absl::OkStatus();
      case '(':
      case '0':
      case '1':
      case '2':
      case 'N':
      case ')':
      case ']':
      case '}':
      case 'a':
      case 'e':
      case 's':
      case 'u':
      case 't':
      case 'l':
      case 'd':
      case 'R':
      case 'b':
      case 'o':
      case 'Q':
      case 0x81:
      case 0x85:
      case 0x86:
      case 0x87:
      case 0x88:
      case 0x89:
      case 0x8f:
      case 0x90:
      case 0x91:
      case 0x92:
      case 0x93:
      case 0x94:
      case 0x97:
      case 0x98:
        break;
      case 'K':
      case 0x80:
      case 0x82:
        fixed = 1;
        break;
      case 'M':
      case 0x83:
        fixed = 2;
        break;
      case 'J':
      case 0x84:
        fixed = 4;
        break;
      case 'G':
        fixed = 8;
        break;
      case 'h':
      case 'q':  // BINGET, BINPUT
        memo_bytes = 1;
        break;
      case 'j':
      case 'r':  // LONG_BINGET, LONG_BINPUT
        memo_bytes = 4;
        break;
      case 0x8a:
      case 'U':
      case 0x8c:
      case 'C':  // LONG1, SHORT_BINSTRING/UNICODE/BYTES
        length_bytes = 1;
        break;
      case 0x8b:
      case 'T':
      case 'X':
      case 'B':  // LONG4, BINSTRING, BINUNICODE, BINBYTES
        length_bytes = 4;
        break;
      case 0x8d:
      case 0x8e:
      case 0x96:  // BINUNICODE8, BINBYTES8, BYTEARRAY8
        length_bytes = 8;
        break;
      case 0x95:  // FRAME: its length is of the frame's opcodes, which follow it
        if (size - at < 8) return bad("frame length");
        if (LittleEndian(pickle, at, 8) > size - at - 8) return bad("frame");
        at += 8;
        continue;
      case 'c':
      case 'i':  // GLOBAL, INST: module and name lines
        lines = 2;
        break;
      case 'I':
      case 'L':
      case 'F':
      case 'S':
      case 'V':
      case 'P':
      case 'g':
      case 'p':
        lines = 1;
        break;
      default:
        return absl::OkStatus();  // not an opcode this walk knows: the unpickler refuses it
    }
    if (fixed > 0) {
      if (size - at < static_cast<size_t>(fixed)) return bad("argument");
      at += fixed;
    } else if (memo_bytes > 0) {
      if (size - at < static_cast<size_t>(memo_bytes)) return bad("memo index");
      if (LittleEndian(pickle, at, memo_bytes) >= size) return bad("memo index");
      at += memo_bytes;
    } else if (length_bytes > 0) {
      if (size - at < static_cast<size_t>(length_bytes)) return bad("length");
      const uint64_t length = LittleEndian(pickle, at, length_bytes);
      at += length_bytes;
      if (length > size - at) return bad("string or bytes");
      at += length;
    }
    for (int i = 0; i < lines; ++i) {
      const size_t end = pickle.find('\n', at);
      if (end == absl::string_view::npos) return bad("line");
      at = end + 1;
    }
  }
  return absl::OkStatus();
}

}  // namespace lidarcast::internal
