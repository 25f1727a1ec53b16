"""The paper's experiments and their reports."""
