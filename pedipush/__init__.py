"""pedipush: staircase clutter clearing by quadrupedal pedipulation."""

__version__ = "0.1.0"
