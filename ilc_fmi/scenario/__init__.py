"""A scenario: SSP archives read and written, scenario sources, `--set` overrides, the catalogue, the
initial state and the resume state's schema."""
