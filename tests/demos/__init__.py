"""Tests of the numbered demo scripts in ``demos/``."""
