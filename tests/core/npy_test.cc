#include "lidarcast/io/npy.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_paths.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

class NpyTest : public testing::TempDirTest {
 protected:
  void WriteBytes(const fs::path& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
  }
  // What numpy 1.24's np.save writes for a header dict (format 1.0, padded to 64 bytes).
  static std::string NumpyHeader(const std::string& dict) {
    std::string padded = dict;
    while ((10 + padded.size() + 1) % 64 != 0) padded.push_back(' ');
    padded.push_back('\n');
    std::string out("\x93NUMPY\x01\x00", 8);
    out.push_back(static_cast<char>(padded.size() & 0xff));
    out.push_back(static_cast<char>(padded.size() >> 8));
    return out + padded;
  }
};

TEST_F(NpyTest, Float32RoundTrip) {
  const std::vector<float> data = {1.0f, -1.0f, 2.5f, 3.0f, 4.0f, 5.0f};
  ASSERT_TRUE(WriteNpy(dir() / "a.npy", {2, 3}, data).ok());
  absl::StatusOr<NpyArray> back = ReadNpy(dir() / "a.npy");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->dtype, NpyDtype::kFloat32);
  EXPECT_EQ(back->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(back->f32, data);
  EXPECT_EQ(fs::file_size(dir() / "a.npy") % 16, 8u);  // 128-byte header + 24 data bytes
}

TEST_F(NpyTest, Int32AndOneDimensionalRoundTrip) {
  const std::vector<int32_t> data = {-1, 7, 123456};
  ASSERT_TRUE(WriteNpy(dir() / "i.npy", {3}, data).ok());
  absl::StatusOr<NpyArray> back = ReadNpy(dir() / "i.npy");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->dtype, NpyDtype::kInt32);
  EXPECT_EQ(back->i32, data);
}

TEST_F(NpyTest, WritesExactlyWhatNumpyWrites) {
  const std::vector<float> data = {0, 1, 2, 3, 4, 5};
  ASSERT_TRUE(WriteNpy(dir() / "a.npy", {2, 3}, data).ok());
  std::ifstream in(dir() / "a.npy", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string header =
      NumpyHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }");
  ASSERT_EQ(header.size(), 128u);
  EXPECT_EQ(bytes.substr(0, 128), header);
}

TEST_F(NpyTest, ReadsANumpyFileAndZeroDimensions) {
  std::string bytes = NumpyHeader("{'descr': '<i4', 'fortran_order': False, 'shape': (2,), }");
  const int32_t values[2] = {-1, 7};
  bytes.append(reinterpret_cast<const char*>(values), sizeof(values));
  WriteBytes(dir() / "n.npy", bytes);
  absl::StatusOr<NpyArray> a = ReadNpy(dir() / "n.npy");
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->i32, (std::vector<int32_t>{-1, 7}));
  ASSERT_TRUE(WriteNpy(dir() / "e.npy", {0, 3}, absl::Span<const float>()).ok());
  EXPECT_EQ(ReadNpy(dir() / "e.npy")->element_count(), 0);
}

TEST_F(NpyTest, RejectsWhatItCannotRead) {
  WriteBytes(dir() / "bad.npy", "not numpy at all");
  EXPECT_EQ(ReadNpy(dir() / "bad.npy").status().code(), absl::StatusCode::kDataLoss);
  WriteBytes(dir() / "f.npy",
             NumpyHeader("{'descr': '<f4', 'fortran_order': True, 'shape': (1,), }") +
                 std::string(4, '\0'));
  EXPECT_NE(ReadNpy(dir() / "f.npy").status().message().find("Fortran"), std::string::npos);
  WriteBytes(dir() / "d.npy",
             NumpyHeader("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }") +
                 std::string(8, '\0'));
  EXPECT_NE(ReadNpy(dir() / "d.npy").status().message().find("<f8"), std::string::npos);
  WriteBytes(dir() / "t.npy",
             NumpyHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }") +
                 std::string(12, '\0'));
  EXPECT_NE(ReadNpy(dir() / "t.npy").status().message().find("data bytes"), std::string::npos);
  EXPECT_EQ(ReadNpy(dir() / "missing.npy").status().code(), absl::StatusCode::kNotFound);
  // 2^62 x 4 elements: the product wraps to 0 in 64 bits, which an empty file would match.
  WriteBytes(dir() / "o.npy", NumpyHeader("{'descr': '<f4', 'fortran_order': False, "
                                          "'shape': (4611686018427387904, 4), }"));
  EXPECT_NE(ReadNpy(dir() / "o.npy").status().message().find("data bytes"), std::string::npos);
}

TEST_F(NpyTest, WriteChecksTheShape) {
  const std::vector<float> data = {1, 2, 3};
  EXPECT_FALSE(WriteNpy(dir() / "x.npy", {2, 2}, data).ok());
}

}  // namespace
}  // namespace lidarcast
