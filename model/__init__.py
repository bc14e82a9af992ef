"""The anticipation model: anticipator interface, Dual-Branch model, encoders, datasets, training, evaluation."""
