"""Files the tool reads from and writes to: only regular files, atomic replaces, folders it owns, zip
archives and TOML."""
