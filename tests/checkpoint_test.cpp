// Checkpoint files: round trip, PyTorch state_dict names and shapes for both models,
// atomic writes, and one clear line for every bad file.
#include <gtest/gtest.h>

#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "tests/scratch_test.hpp"
#include "generator/catalog.hpp"
#include "train/checkpoint.hpp"

namespace raygate::train {
namespace {

namespace fs = std::filesystem;

class CheckpointTest : public ScratchTest {
 protected:
  CheckpointTest() : ScratchTest("ckpt") {}
};

Checkpoint small_checkpoint() {
  Checkpoint c;
  c.model_kind = "ga";
  c.vocabulary = {"Go", "to", "the", "torch"};
  c.height = 36;
  c.width = 52;
  c.epoch = 3;
  c.model_config_json = R"({"height":36})";
  c.train_config_json = R"({"lr":0.0007})";
  c.trainer_state_json = R"({"seed":5})";
  c.tool_version = "test";
  c.parameters.push_back({"conv1.weight", {2, 3, 2, 2}, std::vector<float>(24)});
  c.parameters.push_back({"a.bias", {2}, {1.5f, -2.25f}});
  for (size_t i = 0; i < 24; ++i) c.parameters[0].values[i] = 0.1f * static_cast<float>(i) - 1;
  c.optimizer["square_avg"] = {{"conv1.weight", {2, 3, 2, 2}, std::vector<float>(24, 0.5f)},
                               {"a.bias", {2}, {3, 4}}};
  c.optimizer_json = R"({"step":7})";
  return c;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(CheckpointTest, RoundTripKeepsEveryTensorAndAttribute) {
  const Checkpoint c = small_checkpoint();
  save_checkpoint(path("c.h5"), c);
  const Checkpoint r = load_checkpoint(path("c.h5"));
  EXPECT_EQ(r.model_kind, "ga");
  EXPECT_EQ(r.vocabulary, c.vocabulary);
  EXPECT_EQ(r.height, 36);
  EXPECT_EQ(r.width, 52);
  EXPECT_EQ(r.epoch, 3);
  EXPECT_EQ(r.format_version, kCheckpointFormatVersion);
  EXPECT_EQ(r.model_config_json, c.model_config_json);
  EXPECT_EQ(r.train_config_json, c.train_config_json);
  EXPECT_EQ(r.trainer_state_json, c.trainer_state_json);
  EXPECT_EQ(r.optimizer_json, c.optimizer_json);
  ASSERT_EQ(r.parameters.size(), 2u);
  // state_dict order survives (HDF5 itself lists names alphabetically).
  EXPECT_EQ(r.parameters[0].name, "conv1.weight");
  EXPECT_EQ(r.parameters[1].name, "a.bias");
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r.parameters[i].shape, c.parameters[i].shape);
    EXPECT_EQ(r.parameters[i].values, c.parameters[i].values);
  }
  ASSERT_EQ(r.optimizer.count("square_avg"), 1u);
  EXPECT_EQ(r.optimizer.at("square_avg")[1].values, (std::vector<float>{3, 4}));
  EXPECT_FALSE(fs::exists(path("c.h5") + ".tmp-" + std::to_string(getpid())));
}

TEST_F(CheckpointTest, FailedSaveLeavesTheOldFileAndNoTemporary) {
  save_checkpoint(path("c.h5"), small_checkpoint());
  Checkpoint bad = small_checkpoint();
  bad.epoch = 99;
  bad.parameters[1].values.push_back(0);  // 3 values for shape [2]
  const std::string msg = error_of([&] { save_checkpoint(path("c.h5"), bad); });
  EXPECT_NE(msg.find(path("c.h5")), std::string::npos) << msg;
  EXPECT_EQ(load_checkpoint(path("c.h5")).epoch, 3);
  for (const auto& e : fs::directory_iterator(dir_)) EXPECT_EQ(e.path().filename(), "c.h5");
}

TEST_F(CheckpointTest, SavingRemovesTemporariesOfKilledWriters) {
  // A writer killed mid-save leaves <path>.tmp-<pid>; pid 2^22+1 is above Linux's pid_max
  // default, so no such process exists. A live process's temporary is left alone.
  std::ofstream(path("c.h5") + ".tmp-4194305") << "partial";
  std::ofstream(path("c.h5") + ".tmp-1") << "init's";
  save_checkpoint(path("c.h5"), small_checkpoint());
  EXPECT_FALSE(fs::exists(path("c.h5") + ".tmp-4194305"));
  EXPECT_TRUE(fs::exists(path("c.h5") + ".tmp-1"));
  EXPECT_EQ(load_checkpoint(path("c.h5")).epoch, 3);
}

TEST_F(CheckpointTest, BadFilesGiveOneLineNamingTheFile) {
  const std::string missing = path("missing.h5");
  EXPECT_NE(error_of([&] { load_checkpoint(missing); }).find(missing + ": cannot open"), std::string::npos);
  std::ofstream(path("text.h5")) << "hello, not hdf5\n";
  EXPECT_EQ(error_of([&] { load_checkpoint(path("text.h5")); }), path("text.h5") + ": not an HDF5 file");
  std::ofstream(path("empty.h5")).close();
  EXPECT_EQ(error_of([&] { load_checkpoint(path("empty.h5")); }), path("empty.h5") + ": not an HDF5 file");

  // Truncated: half of a real checkpoint.
  save_checkpoint(path("whole.h5"), small_checkpoint());
  fs::copy_file(path("whole.h5"), path("half.h5"));
  fs::resize_file(path("half.h5"), fs::file_size(path("whole.h5")) / 2);
  const std::string half = error_of([&] { load_checkpoint(path("half.h5")); });
  EXPECT_EQ(half.rfind(path("half.h5") + ": ", 0), 0u) << half;
  EXPECT_EQ(half.find('\n'), std::string::npos) << half;

  Checkpoint future = small_checkpoint();
  future.format_version = kCheckpointFormatVersion + 1;
  save_checkpoint(path("future.h5"), future);
  EXPECT_NE(error_of([&] { load_checkpoint(path("future.h5")); }).find("newer than this raygate reads"),
            std::string::npos);
}

TEST_F(CheckpointTest, AFlippedTensorValueFailsItsChecksum) {
  save_checkpoint(path("c.h5"), small_checkpoint());
  {  // Overwrite one tensor's values behind the checksum's back.
    hid_t f = H5Fopen(path("c.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t ds = H5Dopen2(f, "a.bias", H5P_DEFAULT);
    const float v[2] = {1.5f, -2.0f};
    H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v);
    H5Dclose(ds);
    H5Fclose(f);
  }
  EXPECT_EQ(error_of([&] { load_checkpoint(path("c.h5")); }),
            path("c.h5") + ": tensor a.bias fails its checksum (the file is corrupt)");
}

TEST_F(CheckpointTest, KindAndImageSizeMismatchesAreClear) {
  Checkpoint c = small_checkpoint();
  c.model_kind = "concat";
  c.height = 84;
  c.width = 150;
  EXPECT_EQ(error_of([&] { require_model_kind("ckpt.h5", c, "ga"); }), "ckpt.h5: checkpoint is a concat model, expected ga");
  EXPECT_EQ(error_of([&] { require_image_size("ckpt.h5", c, 168, 300); }),
            "ckpt.h5: checkpoint image size 84x150, data is 168x300");
  EXPECT_NO_THROW(require_model_kind("ckpt.h5", c, "concat"));
  EXPECT_NO_THROW(require_image_size("ckpt.h5", c, 84, 150));
}

}  // namespace
}  // namespace raygate::train
