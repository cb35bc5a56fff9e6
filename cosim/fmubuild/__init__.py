"""Building slaves (ours and users') into FMUs: the build, the C export layers that run
inside other tools' processes, and what an FMU bundles (the guard, private names)."""
