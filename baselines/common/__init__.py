"""Machinery shared by every baseline: configs, run directories, training monitor, plots."""
