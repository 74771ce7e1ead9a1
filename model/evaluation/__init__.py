"""Evaluation of a network on data set splits and their perturbed variants."""
