"""Reference baselines for pz_faultyrobots: PPO and A2C (Stable-Baselines3) so far.

``python -m baselines train|evaluate|plot`` (also the ``faultyrobots`` console script) runs them.
"""
