"""Rerun: recording both processes' signals, the layout (blueprint), and the viewers."""
