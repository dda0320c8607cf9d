#pragma once
// The 18 objects and 70 instructions of data/, and which objects an instruction describes,
// derived from object attributes (type, colour, size word, size scalar).
#include <optional>
#include <string>
#include <vector>

namespace raygate {

enum class ObjectType { Torch, Pillar, Keycard, Skullkey, Armor };
enum class Colour { Red, Green, Blue, Yellow };
enum class SizeWord { None, Short, Tall };
enum class Superlative { None, Largest, Smallest };
enum class Split { Train, Test };

struct ObjectKind {
  int id = 0;
  std::string name;  // "tall red pillar"
  ObjectType type = ObjectType::Torch;
  Colour colour = Colour::Red;
  SizeWord size_word = SizeWord::None;
  double size = 0;  // the original's on-screen pixel count; orders superlatives
  double width = 0;   // sprite extent in world units (drawn by the renderer)
  double height = 0;
};

// "Go to the [superlative] [colour|size word ...] type-or-object", parsed into attributes.
struct Description {
  std::optional<Colour> colour;
  std::optional<SizeWord> size_word;
  std::optional<ObjectType> type;  // nullopt: the word "object", any type
  Superlative superlative = Superlative::None;
};

struct Instruction {
  int id = 0;
  Split split = Split::Train;
  std::string object_phrase;  // "tall red pillar"
  std::string text;           // "Go to the tall red pillar"
  std::vector<int> tokens;    // token ids of every word of text
  Description description;
};

// Objects of the scene are compared by size only when they differ by more than this.
inline constexpr double kSizeThreshold = 100.0;

class Catalog {
 public:
  // The catalog compiled from data/ (objects.csv, instructions.csv, vocabulary.txt).
  static const Catalog& standard();
  // Parses the three files' contents; throws std::runtime_error naming the bad line.
  Catalog(std::string_view objects_csv, std::string_view instructions_csv,
          std::string_view vocabulary_txt);

  const std::vector<ObjectKind>& objects() const { return objects_; }
  const std::vector<Instruction>& instructions() const { return instructions_; }
  const std::vector<std::string>& vocabulary() const { return vocabulary_; }
  const ObjectKind& object(int id) const { return objects_.at(id); }
  const Instruction& instruction(int id) const { return instructions_.at(id); }
  std::vector<int> instructions_of(Split split) const;

  // Token ids of the words of text; throws std::runtime_error naming a word outside the
  // vocabulary (never a silent index).
  std::vector<int> tokenize(const std::string& text) const;
  // Parses an object phrase ("largest blue object"); throws on an unknown word.
  static Description parse_description(const std::string& phrase);
  // The instruction whose text or object phrase is `text`; throws if none.
  const Instruction& find_instruction(const std::string& text) const;

 private:
  std::vector<ObjectKind> objects_;
  std::vector<Instruction> instructions_;
  std::vector<std::string> vocabulary_;
};

// True when the object has the description's colour, size word and type (superlatives
// ignored).
bool has_attributes(const Description& d, const ObjectKind& o);
// True when `o`, placed in a scene of `scene` (which includes o), fits the description:
// attributes match and, for a superlative, o is larger (smaller) by more than kSizeThreshold
// than every other object of the scene with the same attributes.
bool fits(const Description& d, const ObjectKind& o, const std::vector<const ObjectKind*>& scene);

const char* to_string(ObjectType t);
const char* to_string(Colour c);
const char* to_string(Split s);
Split parse_split(const std::string& s);  // "train" | "test"; throws otherwise

}  // namespace raygate
