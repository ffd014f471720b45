"""Tests of the skills package's tools and commands (test modules need unique basenames)."""
