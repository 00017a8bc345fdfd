"""Stray Scanner (strayrobots/scanner) capture folders -> MCAP."""
