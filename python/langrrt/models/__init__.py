"""PyTorch models: modules, networks, training, the planner guide adapter."""
