#include "language/command.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <functional>

#include "world/errors.h"
#include "world/shapes.h"

namespace langrrt {

namespace {

const std::vector<std::string> kVerbs = {"push", "grab", "approach", "touch", "open", "leave", "carry"};
const std::vector<std::string> kRelations = {"left_of", "right_of", "top_of", "bottom_of", "on_the_left_of",
                                             "on_the_right_of", "near", "above", "below"};
const std::vector<std::string> kPrepositions = {"towards", "away_from"};

// The nouns, colours and sizes are the world's own (world/shapes.h), in its order.
template <typename E>
std::vector<std::string> worldNames(int count, const char* (*name)(E)) {
  std::vector<std::string> out;
  for (int i = 0; i < count; ++i) out.emplace_back(name(static_cast<E>(i)));
  return out;
}

bool in(const std::vector<std::string>& v, const std::string& w) { return std::find(v.begin(), v.end(), w) != v.end(); }

[[noreturn]] void fail(const std::string& what) { throw InputError("tree: " + what); }

bool isNounPhrase(const CommandNode& n) {
  const WordClass c = wordClass(n.word);
  return c == WordClass::Noun || c == WordClass::Color || c == WordClass::Size || c == WordClass::Relation;
}

void check(const CommandNode& n, bool top) {
  const WordClass c = wordClass(n.word);
  const size_t k = n.children.size();
  auto arity = [&](size_t lo, size_t hi) {
    if (k < lo || k > hi)
      fail("'" + n.word + "' takes " + (lo == hi ? std::to_string(lo) : std::to_string(lo) + " or " + std::to_string(hi)) +
           " argument(s), got " + std::to_string(k) + " in " + toSexpr(n));
  };
  switch (c) {
    case WordClass::Seq:
      if (!top) fail("seq may only be the whole command");
      if (k < 1) fail("seq needs at least one sentence");
      for (const auto& s : n.children) {
        if (wordClass(s.word) != WordClass::Verb) fail("every part of seq must be a sentence, got " + toSexpr(s));
        check(s, false);
      }
      return;
    case WordClass::Verb: {
      const bool destination = n.word == "push" || n.word == "carry";
      arity(1, destination ? 2 : 1);
      if (!isNounPhrase(n.children[0])) fail("the patient of '" + n.word + "' must be a noun phrase");
      if (k == 2 && wordClass(n.children[1].word) != WordClass::Preposition)
        fail("the second argument of '" + n.word + "' must be towards or away_from");
      break;
    }
    case WordClass::Noun:
      arity(0, 0);
      break;
    case WordClass::Color:
    case WordClass::Size:
    case WordClass::Preposition:
      arity(1, 1);
      if (!isNounPhrase(n.children[0])) fail("'" + n.word + "' takes a noun phrase");
      break;
    case WordClass::Relation:
      arity(2, 2);
      if (!isNounPhrase(n.children[0]) || !isNounPhrase(n.children[1]))
        fail("'" + n.word + "' takes two noun phrases");
      break;
  }
  if (top && c != WordClass::Verb) fail("a command must be a sentence or seq, got " + toSexpr(n));
  for (const auto& ch : n.children) check(ch, false);
}

}  // namespace

const std::vector<std::string>& lexiconWords(WordClass c) {
  static const std::vector<std::string> nouns = worldNames<Shape>(kNumShapes, shapeName);
  static const std::vector<std::string> colors = worldNames<Color>(kNumColors, colorName);
  static const std::vector<std::string> sizes = worldNames<Size>(2, sizeName);
  static const std::vector<std::string> none;
  // In WordClass's order; Seq is a word of no class's list.
  static const std::vector<std::string>* const by_class[] = {&kVerbs, &nouns, &colors, &sizes, &kRelations,
                                                             &kPrepositions, &none};
  return *by_class[static_cast<int>(c)];
}

WordClass wordClass(const std::string& w) {
  if (w == "seq") return WordClass::Seq;
  for (WordClass c : {WordClass::Verb, WordClass::Noun, WordClass::Color, WordClass::Size, WordClass::Relation,
                      WordClass::Preposition})
    if (in(lexiconWords(c), w)) return c;
  fail("unknown word '" + w + "'");
}

CommandNode parseCommandTree(const std::string& text) {
  std::vector<std::string> tokens;
  std::string cur;
  for (char ch : text) {
    if (ch == '(' || ch == ')' || std::isspace(static_cast<unsigned char>(ch))) {
      if (!cur.empty()) tokens.push_back(cur), cur.clear();
      if (ch == '(' || ch == ')') tokens.emplace_back(1, ch);
    } else {
      cur += ch;
    }
  }
  if (!cur.empty()) tokens.push_back(cur);
  size_t pos = 0;
  std::function<CommandNode()> read = [&]() -> CommandNode {
    if (pos >= tokens.size()) fail("unexpected end");
    const std::string tok = tokens[pos++];
    if (tok == ")") fail("unexpected ')'");
    if (tok != "(") {
      wordClass(tok);
      return {tok, {}};
    }
    if (pos >= tokens.size() || tokens[pos] == "(" || tokens[pos] == ")") fail("expected a word after '('");
    CommandNode n{tokens[pos++], {}};
    wordClass(n.word);
    while (pos < tokens.size() && tokens[pos] != ")") n.children.push_back(read());
    if (pos >= tokens.size()) fail("missing ')'");
    ++pos;
    return n;
  };
  if (tokens.empty()) fail("empty");
  CommandNode root = read();
  if (pos != tokens.size()) fail("trailing text after the tree");
  check(root, true);
  return root;
}

std::string toSexpr(const CommandNode& n) {
  if (n.children.empty()) return n.word;
  std::string s = "(" + n.word;
  for (const auto& c : n.children) s += " " + toSexpr(c);
  return s + ")";
}

std::string describe(const CommandNode& np) {
  std::string adjectives;
  const CommandNode* n = &np;
  const WordClass c = wordClass(n->word);
  if (c == WordClass::Relation) {
    std::string rel = n->word;
    std::replace(rel.begin(), rel.end(), '_', ' ');
    return describe(n->children[0]) + " " + rel + " " + describe(n->children[1]);
  }
  while (!n->children.empty()) {
    if (wordClass(n->word) == WordClass::Relation) {  // an adjective over a relation: "the red (ball left of ...)"
      const std::string inner = describe(*n);
      return "the " + adjectives + inner.substr(4);
    }
    adjectives += n->word + " ";
    n = &n->children[0];
  }
  return "the " + adjectives + n->word;
}

}  // namespace langrrt
