"""Datasets -> MCAP through the contract in `data_schemas`."""
