"""Tools around finished runs and the code: benchmarks, replay, publishing, listing runs, generated docs,
screenshots of recordings."""
