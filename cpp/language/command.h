// Command trees in C++: the s-expressions of DESIGN §3, read and checked against the lexicon.
#pragma once

#include <string>
#include <vector>

namespace langrrt {

/// One node of a command tree: a lexicon word (or `seq`) and its arguments in slot order.
struct CommandNode {
  std::string word;
  std::vector<CommandNode> children;
};

enum class WordClass { Verb, Noun, Color, Size, Relation, Preposition, Seq };

/// The lexicon's words of one class (none for Seq), in the order the Python lexicon lists them
/// (it reads them from here: _core.vocabulary()). Nouns, colours and sizes are the world's
/// shapes, colours and sizes (world/shapes.h).
const std::vector<std::string>& lexiconWords(WordClass c);

/// The class of a lexicon word; throws InputError for a word outside the lexicon.
WordClass wordClass(const std::string& word);

/// Parses "(push (red block) (towards house))" and checks every node's class and arity against
/// the grammar (verbs take a patient and, push and carry, an optional destination; a colour or
/// size one noun phrase; a relation two; a preposition one; seq at least one sentence, top level
/// only). Throws InputError("tree: ...") naming what is wrong.
CommandNode parseCommandTree(const std::string& text);

/// The tree back as an s-expression.
std::string toSexpr(const CommandNode& node);

/// A noun phrase in words, for explanations: "the red ball below the black triangle".
std::string describe(const CommandNode& np);

}  // namespace langrrt
