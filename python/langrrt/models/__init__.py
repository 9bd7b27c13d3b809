"""The scene-view models (PyTorch), one job per module: basics (clause plans, module keys, move
scale, likelihood), view (the scene view's geometry), cnn (the scene CNNs), word (a word module),
head (the proposal head), network (the compositional network and BoW), cache (features per
arrangement), data (demonstrations), frames (the network along demonstrations), train, loading,
objects (which object a map picks out), diagnostics, guide (the planner adapter), rollout (the
greedy RNN-Only baseline and closed-loop reach), dagger (demonstrations from the model's
states) and recipe (the shipped models' training flags)."""
