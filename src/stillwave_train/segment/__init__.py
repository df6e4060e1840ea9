"""Water segmentation: the TFLite importer (start of fine-tuning), training data, training."""
