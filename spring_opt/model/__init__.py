"""The actuator model: problem data, topologies, trajectories, the physics (eqs. 1-14) and the CasADi
Functions of one period (period.py), compiled once per machine (compiled.py). docs/model.md."""
