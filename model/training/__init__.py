"""Training: loss, data loading with cached neighbourhoods, the training command."""
