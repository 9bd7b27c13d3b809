"""Episodes: map distributions (maps), command-first episodes (scenario), the expert that solves
them (expert), verification and shortcutting (verify), and episode and demonstration files
written by a process pool (files)."""
