"""Many runs: sweeps, the reflex ablation, the benchmark."""
