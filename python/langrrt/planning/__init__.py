"""Planning: `plan` (the language RRT on an episode, through the guide a planner names), the
planners' names and defaults (defaults), and the lexicon's TorchScript export that the C++ guide
runs (export)."""
