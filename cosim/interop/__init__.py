"""Other tools: the SSP export and cross-runs of it in libcosim, ecos and fmpy."""
