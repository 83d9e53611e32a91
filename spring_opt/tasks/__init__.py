"""Tasks beyond the sinusoid: periodic trajectories fitted from samples or read from Fourier
coefficients (trajectory_fit.py, fourier_fit.py), and weighted task sets (taskset.py)."""
