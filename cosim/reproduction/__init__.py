"""The papers' reproduction: claims, the report, reuse of unchanged runs, one module per paper."""
