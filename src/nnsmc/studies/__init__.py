"""Studies built from runs: experiments from files (configuration, running, summaries: reproduce,
compare), parameter sweeps (sweeps/), gain tuning (tuning), benchmarks (bench) and the result folders
they write (outputs)."""
