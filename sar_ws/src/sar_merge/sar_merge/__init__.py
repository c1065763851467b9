"""Ground-station map merging: SIFT and connected-component keypoints with RANSAC
(dissertation 4.2)."""
