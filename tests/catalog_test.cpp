// The catalog: objects, instructions, vocabulary, and which objects an instruction describes.
#include <gtest/gtest.h>

#include <set>

#include "generator/catalog.hpp"
#include "generator/episode.hpp"

namespace raygate {
namespace {

std::set<std::string> names(const std::vector<int>& ids) {
  std::set<std::string> out;
  for (int id : ids) out.insert(Catalog::standard().object(id).name);
  return out;
}

TEST(Catalog, HasTheSpecsObjectsInstructionsAndVocabulary) {
  const auto& c = Catalog::standard();
  EXPECT_EQ(c.objects().size(), 18u);
  EXPECT_EQ(c.instructions().size(), 70u);
  EXPECT_EQ(c.instructions_of(Split::Train).size(), 55u);
  EXPECT_EQ(c.instructions_of(Split::Test).size(), 15u);
  EXPECT_EQ(c.vocabulary().size(), 17u);
  // The vocabulary is exactly the words of the train instructions.
  std::set<std::string> train_words;
  for (int id : c.instructions_of(Split::Train))
    for (int t : c.instruction(id).tokens) train_words.insert(c.vocabulary()[t]);
  EXPECT_EQ(train_words, std::set<std::string>(c.vocabulary().begin(), c.vocabulary().end()));
}

TEST(Catalog, UnknownWordIsAClearError) {
  try {
    Catalog::standard().tokenize("Go to the purple torch");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'purple'"), std::string::npos) << e.what();
  }
}

// Derived object sets against the attribute rules of docs/world.md, "The task's facts".
TEST(Catalog, DerivedObjectSetsMatchTheSpec) {
  const auto& c = Catalog::standard();
  auto targets = [&](const std::string& phrase) {
    return names(possible_targets(c.find_instruction(phrase), c));
  };
  using S = std::set<std::string>;
  EXPECT_EQ(targets("blue torch"), (S{"short blue torch", "tall blue torch"}));
  EXPECT_EQ(targets("tall pillar"), (S{"tall red pillar", "tall green pillar"}));
  EXPECT_EQ(targets("keycard"), (S{"red keycard", "blue keycard", "yellow keycard"}));
  EXPECT_EQ(targets("short red object"), (S{"short red torch", "short red pillar"}));
  EXPECT_EQ(targets("tall object"), (S{"tall blue torch", "tall red torch", "tall green torch",
                                       "tall red pillar", "tall green pillar"}));
  EXPECT_EQ(targets("yellow object"), (S{"yellow keycard", "yellow skullkey"}));
  EXPECT_EQ(targets("green armor"), (S{"green armor"}));
  // Superlatives: the object must beat every other same-colour object by > 100 in some scene.
  // A scene with a single object of the colour makes it vacuously the largest and smallest:
  // 315 vs 236 is within the threshold, so the yellow objects never appear together.
  EXPECT_EQ(targets("largest yellow object"), (S{"yellow keycard", "yellow skullkey"}));
  EXPECT_EQ(targets("smallest yellow object"), (S{"yellow keycard", "yellow skullkey"}));
  EXPECT_EQ(targets("largest blue object"),
            (S{"tall blue torch", "short blue torch", "blue keycard", "blue skullkey"}));
  EXPECT_EQ(targets("smallest object").count("red skullkey"), 1u);
  EXPECT_EQ(targets("largest object").count("tall red pillar"), 1u);
  EXPECT_EQ(targets("largest object").count("red skullkey"), 0u);
}

TEST(Catalog, SuperlativeFitsOnlyWithMarginAboveThreshold) {
  const auto& c = Catalog::standard();
  const auto d = Catalog::parse_description("largest red object");
  const ObjectKind& pillar = c.object(7);   // tall red pillar 2667
  const ObjectKind& torch = c.object(3);    // tall red torch 2487
  const ObjectKind& keycard = c.object(10); // red keycard 315
  EXPECT_TRUE(fits(d, pillar, {&pillar, &torch, &keycard}));  // 2667 - 2487 = 180 > 100
  EXPECT_FALSE(fits(d, torch, {&pillar, &torch}));
  const ObjectKind& green_pillar = c.object(9);  // 2632: 35 from 2667, not "different"
  const auto any = Catalog::parse_description("largest object");
  EXPECT_FALSE(fits(any, pillar, {&pillar, &green_pillar}));
}

}  // namespace
}  // namespace raygate
