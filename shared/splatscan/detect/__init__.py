"""2D detection: per-view labelled masks with confidences (the paper's step 1)."""
