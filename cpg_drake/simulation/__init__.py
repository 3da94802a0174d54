"""Scenarios, the quadruped diagram and running it."""
