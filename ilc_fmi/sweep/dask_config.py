"""`sweep --dask-config FILE`: Dask settings for the sweep, in Dask's own YAML form.

The file is what `~/.config/dask/*.yaml` holds, for example the TLS files a remote scheduler asks for:

    distributed:
      comm:
        require-encryption: true
        tls:
          ca-file: ca.pem
          client: {cert: client.pem, key: client-key.pem}

Its settings apply while the sweep runs, over Dask's own configuration; `OnDask` builds its client's
`Security` from them. The file is read bounded and total, as every input is: a regular file of at most
MAX_BYTES, YAML without tags (`yaml.safe_load`), a mapping at most MAX_DEPTH deep whose tables are
written out (no alias of a mapping).
"""

from ..files.toml_file import read_text
from .spec import SweepError

MAX_BYTES = 1 << 20
MAX_DEPTH = 16  # Dask's own settings nest 5 deep


def read_settings(path):
    """The settings of the Dask config file `path` as {"dotted.key": value}; SweepError names the file."""
    import yaml

    text = read_text(path, MAX_BYTES, SweepError)
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise SweepError(f"{path}: not valid YAML: {' '.join(str(err).split())}") from None
    except RecursionError:
        raise SweepError(f"{path}: nested more than {MAX_DEPTH} deep") from None
    if not isinstance(loaded, dict):
        raise SweepError(f"{path}: not a Dask config file (a mapping of settings, such as distributed: ...)")
    settings, tables, seen = {}, [("", loaded, 1)], set()
    while tables:
        prefix, table, depth = tables.pop()
        if depth > MAX_DEPTH:
            raise SweepError(f"{path}: nested more than {MAX_DEPTH} deep")
        if id(table) in seen:  # an alias: a few lines of them would make exponentially many settings
            raise SweepError(f"{path}: {prefix.rstrip('.')}: a YAML alias of a mapping; write the settings out")
        seen.add(id(table))
        for key, value in table.items():
            if not isinstance(key, str) or not key or "." in key:
                raise SweepError(f"{path}: {prefix}{key!r}: a setting's name is a word (no dots)")
            if isinstance(value, dict) and value:
                tables.append((f"{prefix}{key}.", value, depth + 1))
            else:
                settings[prefix + key] = value
    return settings
