"""navtactic: two-level path planning for simulated autonomous driving."""

__version__ = "0.1.0"
