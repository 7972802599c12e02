"""Adapters from the package's envs to other libraries."""
