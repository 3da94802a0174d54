"""Sweeps over scenario fields."""
