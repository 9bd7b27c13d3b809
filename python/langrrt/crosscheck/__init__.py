"""An independent Python world (pybox2d): it cross-checks the C++ physics and is the bench's speed baseline."""
