"""One episode, from a config to its metrics: simulate (``simulate``), record (``recording``), the process's
simulator (``worker``), and timing many episodes in one process (``timing``)."""
