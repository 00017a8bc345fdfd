"""Record3D `.r3d` files (iOS app, zip of JPEG + LZFSE depth + metadata) -> MCAP."""
