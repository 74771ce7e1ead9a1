"""The enhanced DGCNN part-segmentation network (pure tensor code, scriptable)."""
