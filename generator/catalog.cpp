#include "generator/catalog.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "data/embedded.hpp"
#include "base/error_text.hpp"

namespace raygate {
namespace {

std::vector<std::string> split_on(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(s);
  while (std::getline(in, field, sep)) out.push_back(field);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

// Data lines of a file: comments (#) and blank lines dropped; the CSV header too if asked.
std::vector<std::string> data_lines(std::string_view text, bool has_header) {
  std::vector<std::string> lines;
  std::istringstream in{std::string(text)};
  std::string line;
  bool header_seen = !has_header;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      header_seen = true;
      continue;
    }
    lines.push_back(line);
  }
  return lines;
}

ObjectType parse_type(const std::string& s) {
  if (s == "torch") return ObjectType::Torch;
  if (s == "pillar") return ObjectType::Pillar;
  if (s == "keycard") return ObjectType::Keycard;
  if (s == "skullkey") return ObjectType::Skullkey;
  if (s == "armor") return ObjectType::Armor;
  throw std::runtime_error("unknown object type " + quoted(s));
}

std::optional<Colour> colour_word(const std::string& s) {
  if (s == "red") return Colour::Red;
  if (s == "green") return Colour::Green;
  if (s == "blue") return Colour::Blue;
  if (s == "yellow") return Colour::Yellow;
  return std::nullopt;
}

}  // namespace

const char* to_string(ObjectType t) {
  switch (t) {
    case ObjectType::Torch: return "torch";
    case ObjectType::Pillar: return "pillar";
    case ObjectType::Keycard: return "keycard";
    case ObjectType::Skullkey: return "skullkey";
    case ObjectType::Armor: return "armor";
  }
  return "?";
}

const char* to_string(Colour c) {
  switch (c) {
    case Colour::Red: return "red";
    case Colour::Green: return "green";
    case Colour::Blue: return "blue";
    case Colour::Yellow: return "yellow";
  }
  return "?";
}

const char* to_string(Split s) { return s == Split::Train ? "train" : "test"; }

Split parse_split(const std::string& s) {
  if (s == "train") return Split::Train;
  if (s == "test") return Split::Test;
  throw std::runtime_error("unknown split " + quoted(s) + " (expected train or test)");
}

Description Catalog::parse_description(const std::string& phrase) {
  Description d;
  std::istringstream in(phrase);
  std::string w;
  bool has_noun = false;
  while (in >> w) {
    if (has_noun) throw std::runtime_error("word after the noun in '" + phrase + "'");
    if (auto c = colour_word(w)) {
      d.colour = c;
    } else if (w == "short" || w == "tall") {
      d.size_word = w == "short" ? SizeWord::Short : SizeWord::Tall;
    } else if (w == "largest" || w == "smallest") {
      d.superlative = w == "largest" ? Superlative::Largest : Superlative::Smallest;
    } else if (w == "object") {
      has_noun = true;
    } else {
      d.type = parse_type(w);
      has_noun = true;
    }
  }
  if (!has_noun) throw std::runtime_error("no object noun in '" + phrase + "'");
  return d;
}

Catalog::Catalog(std::string_view objects_csv, std::string_view instructions_csv,
                 std::string_view vocabulary_txt) {
  for (const auto& w : data_lines(vocabulary_txt, false)) vocabulary_.push_back(w);
  for (const auto& line : data_lines(objects_csv, true)) {
    auto f = split_on(line, ',');
    if (f.size() != 8) throw std::runtime_error("objects.csv: bad line '" + line + "'");
    ObjectKind o;
    o.id = std::stoi(f[0]);
    o.name = f[1];
    o.type = parse_type(f[2]);
    auto c = colour_word(f[3]);
    if (!c) throw std::runtime_error("objects.csv: unknown colour in '" + line + "'");
    o.colour = *c;
    o.size_word = f[4].empty() ? SizeWord::None : f[4] == "short" ? SizeWord::Short : SizeWord::Tall;
    o.size = std::stod(f[5]);
    o.width = std::stod(f[6]);
    o.height = std::stod(f[7]);
    if (o.id != static_cast<int>(objects_.size()))
      throw std::runtime_error("objects.csv: ids must count up from 0: '" + line + "'");
    objects_.push_back(o);
  }
  for (const auto& line : data_lines(instructions_csv, true)) {
    auto f = split_on(line, ',');
    if (f.size() != 3) throw std::runtime_error("instructions.csv: bad line '" + line + "'");
    Instruction in;
    in.id = std::stoi(f[0]);
    in.split = parse_split(f[1]);
    in.object_phrase = f[2];
    in.text = "Go to the " + f[2];
    in.description = parse_description(f[2]);
    in.tokens = tokenize(in.text);
    if (in.id != static_cast<int>(instructions_.size()))
      throw std::runtime_error("instructions.csv: ids must count up from 0: '" + line + "'");
    instructions_.push_back(in);
  }
}

const Catalog& Catalog::standard() {
  static const Catalog catalog(data::embedded_file("objects.csv"),
                               data::embedded_file("instructions.csv"),
                               data::embedded_file("vocabulary.txt"));
  return catalog;
}

std::vector<int> Catalog::instructions_of(Split split) const {
  std::vector<int> ids;
  for (const auto& in : instructions_)
    if (in.split == split) ids.push_back(in.id);
  return ids;
}

std::vector<int> Catalog::tokenize(const std::string& text) const {
  std::vector<int> tokens;
  std::istringstream in(text);
  std::string w;
  while (in >> w) {
    auto it = std::find(vocabulary_.begin(), vocabulary_.end(), w);
    if (it == vocabulary_.end())
      throw std::runtime_error("unknown word '" + w + "' in instruction '" + text +
                               "' (not in the vocabulary of the train instructions)");
    tokens.push_back(static_cast<int>(it - vocabulary_.begin()));
  }
  if (tokens.empty()) throw std::runtime_error("empty instruction");
  return tokens;
}

const Instruction& Catalog::find_instruction(const std::string& text) const {
  for (const auto& in : instructions_)
    if (in.text == text || in.object_phrase == text) return in;
  tokenize(text);  // names an unknown word, if that is the problem
  throw std::runtime_error("no instruction '" + text + "'");
}

bool has_attributes(const Description& d, const ObjectKind& o) {
  if (d.colour && *d.colour != o.colour) return false;
  if (d.size_word && *d.size_word != o.size_word) return false;
  if (d.type && *d.type != o.type) return false;
  return true;
}

bool fits(const Description& d, const ObjectKind& o, const std::vector<const ObjectKind*>& scene) {
  if (!has_attributes(d, o)) return false;
  if (d.superlative == Superlative::None) return true;
  for (const ObjectKind* other : scene) {
    if (other->id == o.id || !has_attributes(d, *other)) continue;
    double margin = d.superlative == Superlative::Largest ? o.size - other->size : other->size - o.size;
    if (margin <= kSizeThreshold) return false;
  }
  return true;
}

}  // namespace raygate
