"""Designs over grids of tasks: the topology map (topology_map.py) and its files (map_store.py), and the
PEA/SEA threshold (threshold.py). docs/map.md."""
