"""Building FMUs: model descriptions (FMI 2 and 3), C variable tables, code generation, the compilers and
their cache, the binaries' floors, the HTML pages; `plant/` and `controller/` hold what is theirs."""
