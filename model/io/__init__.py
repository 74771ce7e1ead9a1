"""Reading and writing point clouds: the one reader every caller uses."""
