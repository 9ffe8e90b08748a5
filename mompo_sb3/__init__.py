"""MO-MPO for Stable-Baselines3."""
