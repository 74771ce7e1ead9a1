"""Synthetic household objects with grasp labels, the data set files, and augmentation."""
