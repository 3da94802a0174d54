"""§III: the biomimetic controller (sensors, state analysis, reflexes, supervisor, commands)."""
