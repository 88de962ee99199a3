#include "lidarcast/network/model_file.h"

#include <gtest/gtest.h>

#include <fstream>

#include "model_test_util.h"
#include "test_paths.h"

namespace lidarcast {
namespace {

class ModelFileTest : public testing::TempDirTest {
 protected:
  // Saves a small model as m.lcm and reads its bytes back, for tests that corrupt them.
  void SaveSmallModel(std::string* bytes) {
    ModelMetadata m = testing::SmallMetadata();
    TCNet net(m.network);
    ASSERT_TRUE(SaveModel(dir() / "m.lcm", m, net).ok());
    std::ifstream in(dir() / "m.lcm", std::ios::binary);
    bytes->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
};

TEST_F(ModelFileTest, RoundTripKeepsWeightsAndMetadata) {
  ModelMetadata m = testing::SmallMetadata();
  m.provenance.epochs = 7;
  m.provenance.losses = "range 1.0, mask 1.0";
  TCNet net(m.network);
  testing::RandomizeNet(net, 1);
  ASSERT_TRUE(SaveModel(dir() / "m.lcm", m, net).ok());
  absl::StatusOr<LoadedModel> back = LoadModel(dir() / "m.lcm");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->metadata.provenance.epochs, 7);
  EXPECT_EQ(back->metadata.provenance.losses, "range 1.0, mask 1.0");
  EXPECT_EQ(back->metadata.sensor, m.sensor);
  EXPECT_EQ(NetworkConfigToJson(back->metadata.network), NetworkConfigToJson(m.network));
  const StateDict a = GetStateDict(net);
  const StateDict b = GetStateDict(back->net);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  const torch::Tensor x = testing::RandomWindow(2, m.network, 3);
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(net->forward(x).range, back->net->forward(x).range));
  EXPECT_EQ(ReadModelMetadata(dir() / "m.lcm")->network.past_frames, 5);
}

TEST_F(ModelFileTest, RefusesCorruptForeignAndMismatchedFiles) {
  std::ofstream(dir() / "junk.lcm") << "not a model";
  EXPECT_EQ(LoadModel(dir() / "junk.lcm").status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(LoadModel(dir() / "none.lcm").status().code(), absl::StatusCode::kNotFound);

  // A truncated model file.
  ModelMetadata m = testing::SmallMetadata();
  TCNet net(m.network);
  ASSERT_TRUE(SaveModel(dir() / "m.lcm", m, net).ok());
  std::filesystem::copy_file(dir() / "m.lcm", dir() / "cut.lcm");
  std::filesystem::resize_file(dir() / "cut.lcm", std::filesystem::file_size(dir() / "m.lcm") / 2);
  EXPECT_FALSE(LoadModel(dir() / "cut.lcm").ok());

  // A pickle that is a dict but not ours, and one from a future format version.
  c10::impl::GenericDict other(c10::StringType::get(), c10::AnyType::get());
  other.insert("format", std::string("something-else"));
  std::vector<char> bytes = torch::pickle_save(other);
  std::ofstream(dir() / "other.lcm", std::ios::binary).write(bytes.data(), bytes.size());
  EXPECT_NE(LoadModel(dir() / "other.lcm").status().message().find("not a lidarcast model"),
            absl::string_view::npos);
  other.insert_or_assign("format", std::string("lidarcast-model"));
  other.insert("format_version", int64_t{2});
  bytes = torch::pickle_save(other);
  std::ofstream(dir() / "future.lcm", std::ios::binary).write(bytes.data(), bytes.size());
  absl::Status future = LoadModel(dir() / "future.lcm").status();
  EXPECT_EQ(future.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(future.message().find("version 2"), absl::string_view::npos);
}

// LibTorch allocates a record's declared size before reading it; a file that declares more than
// it holds is refused before that (found by tests/fuzz/model_file_fuzzer: out of memory).
TEST_F(ModelFileTest, RefusesRecordsDeclaredLargerThanTheFile) {
  std::string bytes;
  ASSERT_NO_FATAL_FAILURE(SaveSmallModel(&bytes));
  const size_t entry = bytes.find(std::string("PK\x01\x02", 4));
  ASSERT_NE(entry, std::string::npos);
  // The first directory entry's uncompressed size: 2^32 - 2 bytes.
  for (int i = 0; i < 4; ++i) bytes[entry + 24 + i] = static_cast<char>(i == 0 ? 0xfe : 0xff);
  std::ofstream(dir() / "huge.lcm", std::ios::binary) << bytes;
  const absl::Status huge = LoadModel(dir() / "huge.lcm").status();
  EXPECT_EQ(huge.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(huge.message().find("declares 4294967294 bytes"), absl::string_view::npos) << huge;
  EXPECT_TRUE(LoadModel(dir() / "m.lcm").ok());
}

// The unpickler allocates a string's declared length before reading it.
TEST_F(ModelFileTest, RefusesAPickleWhoseStringsDeclareMoreThanItHolds) {
  std::string bytes;
  ASSERT_NO_FATAL_FAILURE(SaveSmallModel(&bytes));
  // BINUNICODE (X) of "lidarcast-model", 15 bytes, made to declare 4 GB.
  const size_t at = bytes.find(std::string("X\x0f\x00\x00\x00lidarcast-model", 20));
  ASSERT_NE(at, std::string::npos);
  for (int i = 1; i <= 4; ++i) bytes[at + i] = static_cast<char>(0xff);
  std::ofstream(dir() / "long.lcm", std::ios::binary) << bytes;
  const absl::Status long_string = LoadModel(dir() / "long.lcm").status();
  EXPECT_EQ(long_string.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(long_string.message().find("string or bytes at byte"), absl::string_view::npos)
      << long_string;
}

TEST_F(ModelFileTest, WeightsOfAnotherArchitectureAreRefusedByName) {
  TCNet small(SmallNetworkConfig());
  NetworkConfig wider = SmallNetworkConfig();
  wider.channels = {8, 16, 64};
  TCNet other(wider);
  absl::Status s = SetStateDict(other, GetStateDict(small));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("wrong shape"), absl::string_view::npos);
  StateDict partial = GetStateDict(small);
  partial.erase("output_layer.conv.bias");
  partial["extra.weight"] = torch::zeros({1});
  s = SetStateDict(small, partial);
  EXPECT_NE(s.message().find("missing 1 (output_layer.conv.bias)"), absl::string_view::npos);
  EXPECT_NE(s.message().find("unexpected 1 (extra.weight)"), absl::string_view::npos);
}

TEST_F(ModelFileTest, SensorMustMatchTheNetwork) {
  ModelMetadata m = testing::SmallMetadata();
  m.sensor = *SensorPreset("hdl64e");
  TCNet net(m.network);
  EXPECT_FALSE(SaveModel(dir() / "m.lcm", m, net).ok());
}

TEST_F(ModelFileTest, ReadsAPlainTorchStateDictWithPrefix) {
  TCNet net(SmallNetworkConfig());
  testing::RandomizeNet(net, 2);
  c10::Dict<std::string, torch::Tensor> weights;
  for (const auto& [name, t] : GetStateDict(net)) weights.insert("model." + name, t);
  c10::impl::GenericDict ckpt(c10::StringType::get(), c10::AnyType::get());
  ckpt.insert("state_dict", weights);
  const std::vector<char> bytes = torch::pickle_save(ckpt);
  std::ofstream(dir() / "ckpt.pt", std::ios::binary).write(bytes.data(), bytes.size());
  absl::StatusOr<StateDict> dict = ReadTorchStateDict(dir() / "ckpt.pt");
  ASSERT_TRUE(dict.ok()) << dict.status();
  TCNet copy(SmallNetworkConfig());
  ASSERT_TRUE(SetStateDict(copy, *dict).ok());
  EXPECT_TRUE(torch::equal(GetStateDict(copy).at("input_layer.conv.weight"),
                           GetStateDict(net).at("input_layer.conv.weight")));
}

}  // namespace
}  // namespace lidarcast
