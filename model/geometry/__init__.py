"""Geometry shared by training and serving: normalisation, resampling, neighbourhoods."""
