"""Evaluation: the Kümmerle relation metric, ATE/RPE with Umeyama alignment, map metrics."""
