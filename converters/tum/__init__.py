"""TUM RGB-D (Sturm et al., IROS 2012) sequence folders -> MCAP."""
