"""The scene-view models (PyTorch), one job per module: basics (clause plans, module keys, move
scale, likelihood), view (the scene view's geometry), cnn (the shared CNN), word (a word module),
head (the proposal head), network (the compositional network and BoW), cache (features per
arrangement), data (demonstrations), train, loading, diagnostics, guide (the planner adapter)
and rollout (the greedy RNN-Only baseline)."""
