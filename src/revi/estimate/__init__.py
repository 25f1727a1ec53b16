"""Estimators of b_vid (video kbps) and c (client render time) per asset (Section 6)."""
