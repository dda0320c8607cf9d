// One-line errors from untrusted text: values echoed into an error (a JSON string, a
// stored training option, a key) come out escaped, so the message the command line prints
// stays one line. Regression for the fuzzer's find: a checkpoint's train_config with
// "loss": "cross-\ntropy" made TrainOptions::from_json throw a two-line message.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "base/error_text.hpp"
#include "eval/table.hpp"
#include "generator/config.hpp"
#include "generator/episode.hpp"
#include "train/trainer.hpp"

namespace raygate {
namespace {

TEST(OneLine, EscapesControlBytesOnly) {
  EXPECT_EQ(one_line("plain text, 'quotes' and UTF-8 \xc3\xa9"), "plain text, 'quotes' and UTF-8 \xc3\xa9");
  EXPECT_EQ(one_line("a\nb\rc\td"), "a\\nb\\rc\\td");
  EXPECT_EQ(one_line(std::string("nul\0bell\a del\x7f", 14)), "nul\\x00bell\\x07 del\\x7f");
  EXPECT_EQ(quoted("cross-\ntropy"), "'cross-\\ntropy'");
}

// The message of what `f` throws; fails the test when it throws nothing.
template <typename F>
std::string message_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  ADD_FAILURE() << "nothing thrown";
  return "";
}

void expect_one_line_naming(const std::string& msg, const std::string& escaped) {
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_NE(msg.find(escaped), std::string::npos) << msg;
}

TEST(OneLine, StoredTrainingOptions) {
  // The fuzzer's input, shortened: a stored option with a line break in its value.
  expect_one_line_naming(message_of([] { train::TrainOptions::from_json(R"({"loss": "cross-\ntropy"})"); }),
                         "'cross-\\ntropy'");
  expect_one_line_naming(message_of([] { train::TrainOptions::from_json(R"({"model": "g\na"})"); }), "'g\\na'");
}

TEST(OneLine, EnvironmentConfig) {
  expect_one_line_naming(message_of([] { EnvConfig::from_json(nlohmann::json::parse(R"({"wid\nth": 80})")); }),
                         "'wid\\nth'");
  expect_one_line_naming(message_of([] { parse_mode("ea\nsy"); }), "'ea\\nsy'");
}

TEST(OneLine, ExperimentPreset) {
  auto validated = [](const char* text) {
    return message_of([text] { eval::ExperimentConfig::from_json(nlohmann::json::parse(text)).validate(); });
  };
  expect_one_line_naming(validated(R"({"name": "a\nb", "rounds": 0})"), "'a\\nb'");
  expect_one_line_naming(validated(R"({"name": "x", "modes": ["ea\nsy"]})"), "'ea\\nsy'");
  expect_one_line_naming(validated(R"({"name": "x", "loss": "l\n1"})"), "'l\\n1'");
  expect_one_line_naming(validated(R"({"na\nme": "x"})"), "'na\\nme'");
}

}  // namespace
}  // namespace raygate
