"""Reference baselines for pz_faultyrobots.

PPO and A2C (Stable-Baselines3; one policy shared by every agent, or one model per agent, and
soccer self-play), and the package's own MADDPG and MQF (Mixed Q-Functionals), all on one run
driver (:mod:`baselines.common.driver`). ``python -m baselines train|evaluate|plot`` (also the
``faultyrobots`` console script) runs them.
"""
