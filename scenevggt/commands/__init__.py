"""One module per subcommand (see scenevggt.cli)."""
