// Bad input to the real `raygate` binary: damaged or wrong shards and checkpoints given to
// every command that reads them, bad flags and bad JSON configs. The rule for each: exit
// non-zero without a signal, exactly one stderr line "raygate: error: ..." naming the file
// (or flag) and the problem, never an HDF5 error stack, no output file left behind, and
// the bad input itself untouched. `verify` reports per shard on stdout ("BAD <file>: ...")
// and must catch every flipped frame chunk.
#include <gtest/gtest.h>

#include <random>

#include "dataset/shard.hpp"
#include "generator/catalog.hpp"
#include "tests/reliability_compare.hpp"
#include "tests/reliability_hdf5_edit.hpp"
#include "tests/reliability_process.hpp"
#include "tests/requirement.hpp"

namespace raygate::reliability {
namespace {

// Good inputs, made once per test process with the real binary (80x48 frames: tiny).
struct Inputs {
  Scratch dir{"badinput"};
  std::string data, shard, ga, concat;  // 80x48
  std::string big_data, big_ga;         // 96x56: "another image size"
};

void must_run(const std::vector<std::string>& args, const std::string& log) {
  const Outcome o = run(args, log);
  if (!o.exited(0)) throw std::runtime_error("setting up failed: " + o.describe());
}

const Inputs& inputs() {
  static const std::unique_ptr<Inputs> in = [] {
    auto p = std::make_unique<Inputs>();
    Inputs& i = *p;
    i.data = i.dir / "data";
    must_run({"generate", "--mode", "easy", "--episodes", "4", "--seed", "41", "--out", i.data, "--width", "80",
              "--height", "48", "--threads", "1", "--quiet"},
             i.dir / "gen");
    i.shard = files_ending(i.data, ".h5").at(0);
    i.ga = i.dir / "ga.h5";
    i.concat = i.dir / "concat.h5";
    i.big_data = i.dir / "big";
    i.big_ga = i.dir / "big_ga.h5";
    const std::vector<std::vector<std::string>> setup{
        {"train", "--data", i.data, "--model", "ga", "--epochs", "1", "--batch", "16", "--threads", "1", "--out", i.ga,
         "--quiet"},
        {"train", "--data", i.data, "--model", "concat", "--epochs", "0", "--threads", "1", "--out", i.concat,
         "--quiet"},
        {"generate", "--mode", "easy", "--episodes", "2", "--seed", "42", "--out", i.big_data, "--width", "96",
         "--height", "56", "--threads", "1", "--quiet"}};
    for (const Outcome& o : run_all(setup, i.dir / "setup"))
      if (!o.exited(0)) throw std::runtime_error("setting up failed: " + o.describe());
    must_run({"train", "--data", i.big_data, "--model", "ga", "--epochs", "0", "--threads", "1", "--out", i.big_ga,
              "--quiet"},
             i.dir / "big-train");
    return p;
  }();
  return *in;
}

// One bad file and the commands to try on it.
struct BadFile {
  std::string name, path;
};

// Outcome of one command on one bad input, checked against the rule; counts into figures.
struct Tally {
  int tried = 0, broken = 0;
  void check(const Outcome& o, const std::vector<std::string>& names, const std::string& label) {
    ++tried;
    const std::string b = error_rule_broken(o, names);
    if (!b.empty()) ++broken;
    EXPECT_EQ(b, "") << label << ": " << o.describe();
  }
  void check(const Outcome& o, const std::string& name, const std::string& label) {
    check(o, std::vector<std::string>{name}, label);
  }
  // verify's own format: one "BAD <file>: <problem>" line per bad shard on stdout, a
  // one-line summary error on stderr.
  void check_verify(const Outcome& o, const std::string& file, const std::string& label) {
    ++tried;
    std::string b;
    if (o.signal) b = "crashed with signal " + std::to_string(o.signal);
    else if (o.exit_code == 0) b = "verify passed a bad file";
    else if (o.out.find("BAD  " + file) == std::string::npos) b = "verify did not name the bad file";
    else if ((o.out + o.err).find("HDF5-DIAG") != std::string::npos) b = "printed an HDF5 error stack";
    else if (lines_of(o.err).size() != 1) b = "more than one stderr line";
    if (!b.empty()) ++broken;
    EXPECT_EQ(b, "") << label << ": " << o.describe();
  }
};

// Damaged and wrong shards, each made from the good one.
std::vector<BadFile> bad_shards(const std::string& dir) {
  const Inputs& in = inputs();
  const auto good = bytes_of(in.shard);
  std::vector<BadFile> out;
  auto add = [&](const std::string& name) -> std::string {
    out.push_back({name, dir + "/" + name + ".h5"});
    return out.back().path;
  };
  put_bytes(add("empty"), {});
  for (double share : {0.01, 0.25, 0.5, 0.75, 0.99}) {
    const std::vector<uint8_t> cut(good.begin(), good.begin() + long(good.size() * share));
    put_bytes(add("truncated-" + std::to_string(int(share * 100)) + "pct"), cut);
  }
  put_bytes(add("truncated-last-byte"), std::vector<uint8_t>(good.begin(), good.end() - 1));
  std::mt19937 rng(5);
  std::vector<uint8_t> noise(good.size());
  for (auto& b : noise) b = uint8_t(rng());
  put_bytes(add("random-bytes"), noise);
  std::string text;
  for (int i = 0; i < 200; ++i) text += "Go to the tall red pillar\n";
  write_text(add("text"), text);
  fs::copy_file(in.ga, add("checkpoint-not-shard"));
  // Valid HDF5, broken schema.
  auto edited = [&](const std::string& name, auto edit) {
    const std::string p = add(name);
    fs::copy_file(in.shard, p);
    edit_hdf5(p, edit);
  };
  const dataset::ShardReader reader(in.shard);
  const hsize_t N = reader.num_steps(), H = 48, W = 80;
  edited("missing-action", [](hid_t f) { delete_object(f, "action"); });
  edited("missing-frames", [](hid_t f) { delete_object(f, "frames"); });
  edited("missing-episode-table", [](hid_t f) { delete_object(f, "episodes"); });
  edited("missing-frame-checksums", [](hid_t f) { delete_object(f, "checksums/frames"); });
  edited("action-int32", [&](hid_t f) { put_dataset(f, "action", H5T_STD_I32LE, {N}, 1); });
  edited("action-too-long", [&](hid_t f) { put_dataset(f, "action", H5T_STD_U8LE, {N + 1}, 1); });
  edited("action-out-of-range", [&](hid_t f) { put_dataset(f, "action", H5T_STD_U8LE, {N}, 7); });
  edited("step-2d", [&](hid_t f) { put_dataset(f, "step", H5T_STD_U16LE, {N, 2}, 0); });
  edited("frames-3d", [&](hid_t f) { put_dataset(f, "frames", H5T_STD_U8LE, {N, H, W}, 0); });
  edited("frames-float", [&](hid_t f) { put_dataset(f, "frames", H5T_IEEE_F32LE, {N, H, W, 3}, 0); });
  edited("schema-from-the-future", [](hid_t f) { put_int_attribute(f, "schema_version", 99); });
  edited("no-schema-version", [](hid_t f) { delete_attribute(f, "schema_version"); });
  edited("other-format", [](hid_t f) { put_string_attribute(f, "format", "some-other-tool"); });
  edited("checksums-not-json", [](hid_t f) { put_string_attribute(f, "checksums", "{crc32: oops"); });
  edited("num-steps-wrong", [&](hid_t f) { put_int_attribute(f, "num_steps", int64_t(N) + 5); });
  edited("height-wrong", [](hid_t f) { put_int_attribute(f, "height", 47); });
  edited("height-negative", [](hid_t f) { put_int_attribute(f, "height", -48); });
  return out;
}

TEST(BadShards, EveryReaderRefusesWithOneLineNamingTheFile) {
  const Inputs& in = inputs();
  Scratch s("bad-shards");
  const auto files = bad_shards(s.path());
  Tally tally;
  for (const auto& f : files) {
    SCOPED_TRACE(f.name);
    const Digest before = digest(f.path);
    const std::string model_out = s / (f.name + "-model.h5"), preds = s / (f.name + "-preds.h5");
    const auto o = run_all({{"info", f.path},
                            {"verify", f.path},
                            {"train", "--data", f.path, "--epochs", "1", "--threads", "1", "--out", model_out, "--quiet"},
                            {"predict", "--checkpoint", in.ga, "--data", f.path, "--out", preds, "--threads", "1",
                             "--quiet"}},
                           s / f.name);
    tally.check(o[0], f.path, "info " + f.name);
    tally.check_verify(o[1], f.path, "verify " + f.name);
    tally.check(o[2], f.path, "train " + f.name);
    tally.check(o[3], f.path, "predict " + f.name);
    EXPECT_FALSE(fs::exists(model_out)) << "train left a checkpoint after refusing its data";
    EXPECT_FALSE(fs::exists(preds)) << "predict left a predictions file after refusing its data";
    EXPECT_EQ(digest(f.path), before) << "a reader changed the bad file";
  }
  EXPECT_TRUE(files_containing(s.path(), ".tmp-").empty()) << "temporaries left behind";
  report_figure("badinput", "bad-input", "shard files x {info, verify, train, predict}", tally.tried, 0, tally.broken,
                {{"files", files.size()}});
}

// A folder of good shards and one bad one: readers of the folder must not skip it silently.
TEST(BadShards, AFolderWithOneBadShardIsRefusedNamingIt) {
  const Inputs& in = inputs();
  Scratch s("bad-folder");
  const std::string dir = s / "data";
  fs::create_directories(dir);
  fs::copy_file(in.shard, dir + "/" + fs::path(in.shard).filename().string());
  const std::string bad = dir + "/shard-zzz.h5";
  const auto good = bytes_of(in.shard);
  put_bytes(bad, std::vector<uint8_t>(good.begin(), good.begin() + long(good.size() / 2)));
  Tally tally;
  const auto o = run_all({{"info", dir},
                          {"verify", dir},
                          {"train", "--data", dir, "--epochs", "1", "--threads", "1", "--out", s / "m.h5", "--quiet"},
                          {"predict", "--checkpoint", in.ga, "--data", dir, "--out", s / "p.h5", "--quiet"}},
                         s / "run");
  tally.check(o[0], bad, "info");
  tally.check_verify(o[1], bad, "verify");
  EXPECT_NE(o[1].out.find("ok   " + dir), std::string::npos) << "verify should still pass the good shard";
  tally.check(o[2], bad, "train");
  tally.check(o[3], bad, "predict");
  report_figure("badinput", "bad-input", "folder with one bad shard", tally.tried, 0, tally.broken);
}

// Flip a byte inside each frame chunk (and each small array's chunk) in turn: verify names
// every one; train and predict stop on a flipped frame instead of learning from it.
TEST(BadShards, VerifyCatchesEveryFlippedDataChunk) {
  const Inputs& in = inputs();
  Scratch s("flips");
  const auto ranges = data_ranges(in.shard);
  const dataset::ShardReader reader(in.shard);
  size_t frame_chunks = 0;
  std::vector<std::vector<std::string>> commands;
  std::vector<std::string> files, labels;
  for (const auto& r : ranges) {
    const std::string p = s / (std::to_string(files.size()) + ".h5");
    flipped_copy(in.shard, p, r.offset + r.size / 2);
    frame_chunks += r.dataset == "frames";
    commands.push_back({"verify", p});
    files.push_back(p);
    labels.push_back(r.dataset + " chunk " + std::to_string(r.chunk));
  }
  ASSERT_EQ(frame_chunks, reader.num_steps()) << "one chunk per frame";
  Tally tally;
  const auto o = run_all(commands, s / "verify");
  for (size_t i = 0; i < o.size(); ++i) tally.check_verify(o[i], files[i], labels[i]);
  // The same damage met by the trainer and predict (a frame chunk in the middle).
  std::string frame_file;
  for (size_t i = 0; i < labels.size(); ++i)
    if (labels[i] == "frames chunk " + std::to_string(reader.num_steps() / 2)) frame_file = files[i];
  ASSERT_FALSE(frame_file.empty());
  const auto t = run_all({{"train", "--data", frame_file, "--epochs", "1", "--threads", "1", "--out", s / "m.h5",
                           "--quiet"},
                          {"predict", "--checkpoint", in.ga, "--data", frame_file, "--out", s / "p.h5", "--quiet"}},
                         s / "readers");
  tally.check(t[0], frame_file, "train on a flipped frame");
  tally.check(t[1], frame_file, "predict on a flipped frame");
  EXPECT_FALSE(fs::exists(s / "p.h5"));
  report_figure("badinput", "bit-flip", "data chunks (verify, train, predict)", tally.tried, 0, tally.broken,
                {{"frame_chunks", frame_chunks}, {"chunks", ranges.size()}});
}

// Flips outside every dataset's data (superblock, object headers, B-trees, heaps,
// attributes): each is caught with one line, or is harmless (verify passes and every array
// reads back identical); never a crash, never a shard that verifies but reads differently.
TEST(BadShards, MetadataFlipsAreCaughtOrHarmless) {
  const Inputs& in = inputs();
  Scratch s("meta-flips");
  const auto ranges = data_ranges(in.shard);
  const uint64_t size = fs::file_size(in.shard);
  auto in_data = [&](uint64_t pos) {
    for (const auto& r : ranges)
      if (pos >= r.offset && pos < r.offset + r.size) return true;
    return false;
  };
  std::vector<uint64_t> metadata;
  for (uint64_t p = 0; p < size; ++p)
    if (!in_data(p)) metadata.push_back(p);
  ASSERT_GT(metadata.size(), 100u);
  // 28 positions spread over the metadata bytes, the superblock's first 96 bytes among them.
  const int kFlips = 28;
  std::vector<uint64_t> picks;
  for (int i = 0; i < 8; ++i) picks.push_back(uint64_t(i) * 12 + 3);
  std::mt19937 rng(77);
  for (int i = 8; i < kFlips; ++i) {
    const size_t lo = metadata.size() * (i - 8) / (kFlips - 8), hi = metadata.size() * (i - 7) / (kFlips - 8);
    picks.push_back(metadata[lo + rng() % std::max<size_t>(1, hi - lo)]);
  }
  std::vector<std::vector<std::string>> commands;
  std::vector<std::string> files;
  for (uint64_t pos : picks) {
    const std::string p = s / ("flip-" + std::to_string(pos) + ".h5");
    flipped_copy(in.shard, p, pos, uint8_t(1u << (pos % 8)));
    files.push_back(p);
    commands.push_back({"verify", p});
    commands.push_back({"info", p});
  }
  const auto o = run_all(commands, s / "run");
  Tally tally;
  int caught = 0, harmless = 0;
  for (size_t i = 0; i < files.size(); ++i) {
    const Outcome &v = o[2 * i], &info = o[2 * i + 1];
    const std::string label = "flip at byte " + std::to_string(picks[i]);
    if (v.exited(0)) {
      ++harmless;
      ++tally.tried;
      const std::string d = shard_difference(files[i], in.shard);
      if (!d.empty()) ++tally.broken;
      EXPECT_EQ(d, "") << label << ": verify passed a shard that reads back differently";
      EXPECT_TRUE(info.exited(0)) << label << ": " << info.describe();
    } else {
      ++caught;
      tally.check_verify(v, files[i], label);
    }
    if (!info.exited(0)) tally.check(info, files[i], "info, " + label);
  }
  report_figure("badinput", "bit-flip", "metadata bytes (verify, info)", tally.tried, 0, tally.broken,
                {{"flips", picks.size()}, {"caught", caught}, {"harmless", harmless}});
}

// Damaged and wrong checkpoints, each made from a good one.
std::vector<BadFile> bad_checkpoints(const std::string& dir) {
  const Inputs& in = inputs();
  const auto good = bytes_of(in.ga);
  std::vector<BadFile> out;
  auto add = [&](const std::string& name) -> std::string {
    out.push_back({name, dir + "/" + name + ".h5"});
    return out.back().path;
  };
  put_bytes(add("empty"), {});
  for (double share : {0.1, 0.5, 0.99})
    put_bytes(add("truncated-" + std::to_string(int(share * 100)) + "pct"),
              std::vector<uint8_t>(good.begin(), good.begin() + long(good.size() * share)));
  std::mt19937 rng(6);
  std::vector<uint8_t> noise(good.size() / 8);
  for (auto& b : noise) b = uint8_t(rng());
  put_bytes(add("random-bytes"), noise);
  write_text(add("text"), "epoch 3, loss 0.1\n");
  fs::copy_file(in.shard, add("shard-not-checkpoint"));
  for (const auto& r : data_ranges(in.ga))
    if (r.dataset == "conv1.weight" || r.dataset == "optimizer/square_avg/fc.weight")
      flipped_copy(in.ga, add("flip-in-" + std::string(r.dataset == "conv1.weight" ? "weights" : "optimizer-state")),
                   r.offset + r.size / 3);
  auto edited = [&](const std::string& name, auto edit) {
    const std::string p = add(name);
    fs::copy_file(in.ga, p);
    edit_hdf5(p, edit);
  };
  edited("missing-tensor", [](hid_t f) { delete_object(f, "policy.weight"); });
  edited("tensor-wrong-shape", [](hid_t f) { put_dataset(f, "fc.bias", H5T_IEEE_F32LE, {511}); });
  edited("tensor-float64", [](hid_t f) { put_dataset(f, "fc.bias", H5T_IEEE_F64LE, {512}); });
  edited("tensor-int32", [](hid_t f) { put_dataset(f, "policy.bias", H5T_STD_I32LE, {3}); });
  edited("format-from-the-future", [](hid_t f) { put_int_attribute(f, "format_version", 99); });
  edited("no-model-kind", [](hid_t f) { delete_attribute(f, "model_kind"); });
  edited("unknown-model-kind", [](hid_t f) { put_string_attribute(f, "model_kind", "lstm"); });
  edited("vocabulary-short", [](hid_t f) { put_string_attribute(f, "vocabulary", R"(["Go","to","the"])"); });
  edited("vocabulary-not-json", [](hid_t f) { put_string_attribute(f, "vocabulary", "Go to the"); });
  edited("image-size-negative", [](hid_t f) { put_int_attribute(f, "image_height", -48); });
  edited("train-config-not-json", [](hid_t f) { put_string_attribute(f, "train_config", "{epochs: 3"); });
  // A Concat network's tensors labelled as GA.
  const std::string relabelled = add("concat-labelled-ga");
  fs::copy_file(in.concat, relabelled);
  edit_hdf5(relabelled, [](hid_t f) { put_string_attribute(f, "model_kind", "ga"); });
  return out;
}

TEST(BadCheckpoints, EveryReaderRefusesWithOneLineNamingTheFile) {
  const Inputs& in = inputs();
  Scratch s("bad-checkpoints");
  const auto files = bad_checkpoints(s.path());
  Tally tally;
  for (const auto& f : files) {
    SCOPED_TRACE(f.name);
    const Digest before = digest(f.path);
    const std::string preds = s / (f.name + "-preds.h5"), warm = s / (f.name + "-warm.h5");
    const auto o = run_all(
        {{"predict", "--checkpoint", f.path, "--data", in.data, "--out", preds, "--threads", "1", "--quiet"},
         {"eval", "--checkpoint", f.path, "--mode", "easy", "--episodes", "2", "--threads", "1"},
         {"train", "--resume", f.path, "--quiet"},
         {"train", "--warm-start", f.path, "--data", in.data, "--epochs", "1", "--threads", "1", "--out", warm,
          "--quiet"}},
        s / f.name);
    tally.check(o[0], f.path, "predict " + f.name);
    tally.check(o[1], f.path, "eval " + f.name);
    tally.check(o[2], f.path, "train --resume " + f.name);
    tally.check(o[3], f.path, "train --warm-start " + f.name);
    EXPECT_FALSE(fs::exists(preds));
    EXPECT_FALSE(fs::exists(warm));
    EXPECT_EQ(digest(f.path), before) << "a reader (or --resume) changed the bad checkpoint";
  }
  EXPECT_TRUE(files_containing(s.path(), ".tmp-").empty()) << "temporaries left behind";
  report_figure("badinput", "bad-input", "checkpoint files x {predict, eval, train --resume, train --warm-start}",
                tally.tried, 0, tally.broken, {{"files", files.size()}});
}

TEST(BadCheckpoints, OtherModelOrImageSizeIsOneLine) {
  const Inputs& in = inputs();
  Scratch s("other-model");
  const Digest concat_before = digest(in.concat), ga_before = digest(in.ga);
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> names;
  };
  // Inference and --warm-start need the weights only; an exact --resume needs the optimiser too.
  const std::string no_optimizer = s / "no-optimizer.h5";
  fs::copy_file(in.ga, no_optimizer);
  edit_hdf5(no_optimizer, [](hid_t f) { delete_object(f, "optimizer"); });
  // Stored training options with a line break in a value (found by fuzz/fuzz_train_config).
  const std::string newline_option = s / "newline-option.h5";
  fs::copy_file(in.ga, newline_option);
  edit_hdf5(newline_option, [](hid_t f) { put_string_attribute(f, "train_config", R"({"loss": "cross-\ntropy"})"); });
  const std::vector<Case> cases{
      {{"train", "--resume", no_optimizer, "--quiet"}, {no_optimizer}},
      {{"train", "--resume", newline_option, "--quiet"}, {newline_option, "'cross-\\ntropy'"}},
      {{"train", "--resume", in.concat, "--model", "ga", "--quiet"}, {in.concat, "concat"}},
      {{"train", "--warm-start", in.concat, "--model", "ga", "--data", in.data, "--epochs", "1", "--out", s / "w1.h5",
        "--quiet"},
       {in.concat, "concat"}},
      {{"train", "--warm-start", in.big_ga, "--data", in.data, "--epochs", "1", "--out", s / "w2.h5", "--quiet"},
       {in.big_ga, "56x96"}},
      {{"train", "--resume", in.ga, "--data", in.big_data, "--quiet"}, {in.ga}},
      {{"predict", "--checkpoint", in.big_ga, "--data", in.data, "--out", s / "p1.h5", "--quiet"}, {in.big_ga}},
      {{"predict", "--checkpoint", in.ga, "--data", in.big_data, "--out", s / "p2.h5", "--quiet"}, {in.ga}},
      {{"eval", "--checkpoint", in.big_ga, "--mode", "easy", "--episodes", "2", "--width", "80", "--height", "48"},
       {in.big_ga}},
  };
  std::vector<std::vector<std::string>> commands;
  for (const auto& c : cases) commands.push_back(c.args);
  const auto o = run_all(commands, s / "run");
  Tally tally;
  for (size_t i = 0; i < cases.size(); ++i) {
    ++tally.tried;
    const std::string b = error_rule_broken(o[i], cases[i].names);
    tally.broken += !b.empty();
    EXPECT_EQ(b, "") << o[i].describe();
  }
  for (const char* out : {"w1.h5", "w2.h5", "p1.h5", "p2.h5"}) EXPECT_FALSE(fs::exists(s / out)) << out;
  EXPECT_EQ(digest(in.concat), concat_before) << "a refused --resume changed the checkpoint";
  EXPECT_EQ(digest(in.ga), ga_before) << "a refused --resume changed the checkpoint";
  report_figure("badinput", "bad-input", "checkpoint of the other model or image size", tally.tried, 0, tally.broken);
}

// A shard whose instructions use words the network does not know: refused by name, never
// fed to the embedding as an out-of-range or re-mapped index.
TEST(Vocabulary, AWordOutsideTheVocabularyIsRefused) {
  const Inputs& in = inputs();
  Scratch s("vocabulary");
  const Catalog& catalog = Catalog::standard();
  try {
    catalog.tokenize("Go to the purple torch");
    ADD_FAILURE() << "tokenize accepted 'purple'";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("purple"), std::string::npos) << e.what();
  }
  const dataset::ShardReader good(in.shard);
  // Re-records the good shard's episodes with `words` as the vocabulary and `retoken` applied.
  auto write_variant = [&](const std::string& name, const std::vector<std::string>& words, auto retoken) {
    const std::string dir = s / name;
    fs::create_directories(dir);
    dataset::ShardMeta meta = good.meta();
    meta.vocabulary = words;
    dataset::ShardWriter w(dir + "/shard-" + name + ".h5", meta, 1);
    for (const auto& e0 : good.episodes()) {
      dataset::EpisodeRecord e = e0;
      retoken(e);
      std::vector<dataset::StepRecord> steps(good.steps().begin() + long(e.first_step),
                                             good.steps().begin() + long(e.first_step) + e.length);
      std::vector<uint8_t> frames(size_t(e.length) * good.frame_bytes());
      for (int k = 0; k < e.length; ++k) good.read_frame(e.first_step + k, frames.data() + size_t(k) * good.frame_bytes());
      w.add_episode(e, steps, frames.data());
    }
    w.commit();
    return dir;
  };
  std::vector<std::string> with_purple = catalog.vocabulary();
  with_purple.push_back("purple");
  const int purple = int(with_purple.size()) - 1;
  const std::string unknown_word = write_variant("purple", with_purple, [&](dataset::EpisodeRecord& e) {
    e.instruction = "Go to the purple torch";
    e.tokens = {0, 1, 2, purple, catalog.tokenize("torch")[0]};
  });
  // The same words in another order: the ids mean other words than the network's.
  std::vector<std::string> shuffled = catalog.vocabulary();
  std::swap(shuffled[3], shuffled[4]);
  const std::string reordered = write_variant("reordered", shuffled, [&](dataset::EpisodeRecord& e) {
    for (auto& t : e.tokens)
      if (t == 3 || t == 4) t = 7 - t;
  });
  Tally tally;
  for (const std::string& dir : {unknown_word, reordered}) {
    SCOPED_TRACE(dir);
    const auto o = run_all({{"train", "--data", dir, "--epochs", "1", "--threads", "1", "--out", dir + "-m.h5", "--quiet"},
                            {"predict", "--checkpoint", in.ga, "--data", dir, "--out", dir + "-p.h5", "--quiet"},
                            {"train", "--warm-start", in.ga, "--data", dir, "--epochs", "1", "--out", dir + "-w.h5",
                             "--quiet"}},
                           dir + "-run");
    for (const auto& r : o) tally.check(r, {fs::path(dir).filename().string(), "vocabulary"}, r.command);
  }
  report_figure("badinput", "bad-input", "instructions with words outside the vocabulary", tally.tried, 0, tally.broken);
}

// Flags and configs: (arguments, text the error must contain).
struct FlagCase {
  std::vector<std::string> args;
  std::string names;
};

void check_flag_cases(const std::vector<FlagCase>& cases, const std::string& target) {
  Scratch s("flags");
  std::vector<std::vector<std::string>> commands;
  for (auto c : cases) {
    for (auto& a : c.args)  // outputs go to the scratch folder
      if (a.rfind("@", 0) == 0) a = s / a.substr(1);
    commands.push_back(c.args);
  }
  const auto o = run_all(commands, s / "run");
  Tally tally;
  for (size_t i = 0; i < cases.size(); ++i) tally.check(o[i], cases[i].names, o[i].command);
  EXPECT_TRUE(files_ending(s.path(), ".h5").empty()) << "a refused command wrote a file";
  report_figure("badinput", "bad-flag", target, tally.tried, 0, tally.broken);
}

TEST(BadFlags, UnknownFlagsAndCommandsAreOneLine) {
  const Inputs& in = inputs();
  check_flag_cases(
      {
          {{"frobnicate"}, "frobnicate"},
          {{"generate", "--bogus"}, "--bogus"},
          {{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "--bogus", "1"}, "--bogus"},
          {{"train", "--data", in.data, "--out", "@t.h5", "--learning-rate", "0.1"}, "--learning-rate"},
          {{"predict", "--checkpoint", in.ga, "--data", in.data, "--out", "@p.h5", "--fast"}, "--fast"},
          {{"eval", "--mode", "easy", "--episode", "3"}, "--episode"},
          {{"dagger", "--out", "@d", "--round", "2"}, "--round"},
          {{"info", in.data, "--verbose"}, "--verbose"},
          {{"verify", in.data, "extra-argument"}, "extra-argument"},
          {{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "-x"}, "-x"},
      },
      "unknown flags and commands");
}

TEST(BadFlags, ZeroNegativeAndNonNumbersAreOneLine) {
  const Inputs& in = inputs();
  auto gen = [](std::vector<std::string> extra) {
    std::vector<std::string> a{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto train = [&](std::vector<std::string> extra) {
    std::vector<std::string> a{"train", "--data", in.data, "--out", "@t.h5", "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto eval = [](std::vector<std::string> extra) {
    std::vector<std::string> a{"eval", "--mode", "easy"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto dagger = [](std::vector<std::string> extra) {
    std::vector<std::string> a{"dagger", "--out", "@d", "--quiet", "--width", "80", "--height", "48"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  check_flag_cases(
      {
          {{"generate", "--mode", "easy", "--episodes", "0", "--out", "@g"}, "--episodes"},
          {{"generate", "--mode", "easy", "--episodes", "-3", "--out", "@g"}, "--episodes"},
          {{"generate", "--mode", "easy", "--episodes", "three", "--out", "@g"}, "--episodes"},
          {{"generate", "--mode", "easy", "--episodes", "2.5", "--out", "@g"}, "--episodes"},
          {gen({"--batch", "0"}), "--batch"},
          {gen({"--threads", "-1"}), "--threads"},
          {gen({"--seed", "-1"}), "--seed"},
          {gen({"--seed", "4294967296"}), "--seed"},
          {gen({"--width", "0"}), "width"},
          {gen({"--height", "-5"}), "height"},
          {gen({"--width", "100000"}), "width"},
          {train({"--epochs", "-1"}), "--epochs"},
          {train({"--batch", "0"}), "--batch"},
          {train({"--threads", "-2"}), "--threads"},
          {train({"--val-fraction", "1.5"}), "--val-fraction"},
          {eval({"--episodes", "0"}), "--episodes"},
          {eval({"--episodes", "-1"}), "--episodes"},
          {eval({"--episodes", "2", "--batch", "0"}), "--batch"},
          {dagger({"--rounds", "0"}), "--rounds"},
          {dagger({"--episodes-per-round", "0"}), "--episodes-per-round"},
          {dagger({"--epochs", "-1"}), "--epochs"},
          {dagger({"--eval-episodes", "-1"}), "--eval-episodes"},
          {{"predict", "--checkpoint", in.ga, "--data", in.data, "--out", "@p.h5", "--batch", "0"}, "--batch"},
          {{"verify", in.data, "--threads", "0"}, "--threads"},
      },
      "zero, negative and non-numeric counts");
}

TEST(BadFlags, UnknownModesModelsSplitsAndNaNRatesAreOneLine) {
  const Inputs& in = inputs();
  auto train = [&](std::vector<std::string> extra) {
    std::vector<std::string> a{"train", "--data", in.data, "--out", "@t.h5", "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto dagger = [](std::vector<std::string> extra) {
    std::vector<std::string> a{"dagger", "--out", "@d", "--quiet", "--width", "80", "--height", "48"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  check_flag_cases(
      {
          {{"generate", "--mode", "nightmare", "--episodes", "2", "--out", "@g"}, "nightmare"},
          {{"eval", "--mode", "nightmare", "--episodes", "2"}, "nightmare"},
          {dagger({"--mode", "nightmare"}), "nightmare"},
          {train({"--model", "lstm"}), "lstm"},
          {dagger({"--model", "lstm"}), "lstm"},
          {{"generate", "--mode", "easy", "--split", "val", "--episodes", "2", "--out", "@g"}, "val"},
          {{"eval", "--mode", "easy", "--split", "val", "--episodes", "2"}, "val"},
          {dagger({"--algo", "ppo"}), "ppo"},
          {{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "--oracle", "psychic"}, "psychic"},
          {{"eval", "--mode", "easy", "--episodes", "2", "--policy", "random"}, "random"},
          {train({"--loss", "l1"}), "l1"},
          {train({"--lr", "nan"}), "--lr"},
          {train({"--lr", "inf"}), "--lr"},
          {train({"--lr", "-0.001"}), "--lr"},
          {train({"--lr", "0"}), "--lr"},
          {train({"--alpha", "nan"}), "--alpha"},
          {train({"--momentum", "nan"}), "--momentum"},
          {train({"--eps", "nan"}), "--eps"},
          {train({"--val-fraction", "nan"}), "--val-fraction"},
          {dagger({"--lr", "nan"}), "--lr"},
          {dagger({"--lr", "inf"}), "--lr"},
          {dagger({"--val-fraction", "nan"}), "--val-fraction"},
          {dagger({"--oracle", "scan"}), "--mirror needs the direct oracle"},
          {dagger({"--relabel", "1.5"}), "--relabel must be in [0, 1]"},
          {train({"--frame-instructions", "0"}), "--frame-instructions must be in [1, 64]"},
          {train({"--batch", "4294967304"}), "--batch"},
          {train({"--recipe", "fancy"}), "--recipe"},
          {train({"--previous-action"}), "--previous-action"},
          {dagger({"--learner-actions", "sample"}), "--learner-actions"},
      },
      "unknown modes, models, splits, algorithms and NaN rates");
}

TEST(BadConfig, EnvironmentJsonIsOneLine) {
  Scratch s("configs");
  const std::vector<std::pair<std::string, std::string>> configs{
      {"not-json", "{\"turn_degrees\": 25,"},
      {"not-an-object", "[1, 2, 3]"},
      {"unknown-key", R"({"colour": "red"})"},
      {"wrong-type", R"({"width": "wide"})"},
      {"negative-turn", R"({"turn_degrees": -5})"},
      {"zero-fov", R"({"fov_degrees": 0})"},
      {"huge-number", R"({"step_length": 1e400})"},
      {"null-value", R"({"room_size": null})"},
      {"int-overflow", R"({"width": 4294967376})"},
      {"newline-in-key", R"({"wid\nth": 80})"},
      {"empty-file", ""},
  };
  std::vector<FlagCase> cases;
  for (const auto& [name, text] : configs) {
    const std::string path = s / (name + ".json");
    write_text(path, text);
    cases.push_back({{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "--config", path}, path});
    cases.push_back({{"eval", "--mode", "easy", "--episodes", "2", "--config", path}, path});
  }
  const std::string missing = s / "missing.json";
  cases.push_back({{"generate", "--mode", "easy", "--episodes", "2", "--out", "@g", "--config", missing}, missing});
  cases.push_back({{"dagger", "--out", "@d", "--config", missing}, missing});
  cases.push_back({{"dagger", "--out", "@d", "--config", s / "negative-turn.json"}, s / "negative-turn.json"});
  check_flag_cases(cases, "environment config JSON files");
}

TEST(BadConfig, ExperimentPresetIsOneLine) {
  Scratch s("experiments");
  const Outcome help = run({"table", "--help"}, s / "help");
  RAYGATE_REQUIRE(help.exited(0), "this raygate has no table command");
  const std::vector<std::pair<std::string, std::string>> presets{
      {"not-json", "{\"name\": \"x\""},
      {"not-an-object", "\"small\""},
      {"unknown-key", R"({"name": "x", "episodes": 5})"},
      {"unknown-mode", R"({"name": "x", "modes": ["nightmare"]})"},
      {"unknown-model", R"({"name": "x", "models": ["lstm"]})"},
      {"unknown-algo", R"({"name": "x", "algos": ["ppo"]})"},
      {"zero-rounds", R"({"name": "x", "rounds": 0})"},
      {"negative-episodes", R"({"name": "x", "episodes_per_round": -4})"},
      {"fractional-episodes-of-a-mode", R"({"name": "x", "modes": ["easy"], "episodes_per_round": {"easy": 2.5}})"},
      {"wrong-type", R"({"name": "x", "epochs": "ten"})"},
      {"rounds-overflow", R"({"name": "x", "rounds": 4294967300})"},
      {"fractional-epochs", R"({"name": "x", "epochs": 2.5})"},
      {"negative-seed", R"({"name": "x", "seed": -1})"},
      {"bad-env", R"({"name": "x", "env": {"width": -1}})"},
      {"newline-in-name", R"({"name": "a\nb", "rounds": 0})"},
      {"newline-in-mode", R"({"name": "x", "modes": ["ea\nsy"]})"},
      {"empty-file", ""},
  };
  std::vector<FlagCase> cases;
  for (const auto& [name, text] : presets) {
    const std::string path = s / (name + ".json");
    write_text(path, text);
    cases.push_back({{"table", "--config", path, "--out", "@results-" + name}, path});
  }
  const std::string missing = s / "missing.json";
  cases.push_back({{"table", "--config", missing, "--out", "@results"}, missing});
  check_flag_cases(cases, "experiment preset JSON files");
}

}  // namespace
}  // namespace raygate::reliability
