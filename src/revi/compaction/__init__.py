"""Compaction of control weights: the composable autoencoder and its baselines."""
