"""§II: the CPG model (Table I, Eqs. 2-5, App. A-B)."""
