"""Scores against the simulator's truth: mIoU, false confidence, the segment baseline."""
