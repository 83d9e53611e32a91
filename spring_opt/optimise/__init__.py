"""The optimal spring: objectives and limits, one topology's search (case.py), its starts, the smooth
NLP, the exact polish and the strategy over topologies (design.py); task sets and off-design drift on
top. docs/design.md."""
