"""The closed loop: the forward plant driven by a current (forward_dynamics.py), the paper's
controllers (eqs. 16-18, controllers.py), runs to periodic steady state (simulate.py) and the sweep over
the controller's bandwidth (bandwidth.py). docs/simulate.md."""
