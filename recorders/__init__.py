"""Live sources -> MCAP, crash-safe."""
