"""The command language: lexicon, grammar, sampler, parser (NLTK + WordNet)."""

from .grammar import command_text, sample_command, sample_sentence
from .lexicon import CLASSES, LEXICON
from .parser import Parse, ParseError, Substitution, parse
from .tree import Node, parse_sexpr

__all__ = ["CLASSES", "LEXICON", "Node", "Parse", "ParseError", "Substitution", "command_text", "parse",
           "parse_sexpr", "sample_command", "sample_sentence"]
