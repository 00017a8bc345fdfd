"""Object memory: per-object capped point sets, states RECENT / RETAINED / REMOVED, change events."""
