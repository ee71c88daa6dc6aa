"""The paper's experiments: Table I, Fig. 2 and Table II, each a set of sweeps plus its tables and claims."""
