"""The core: registry, contracts, assembly, the compiled episode, config schema, errors."""
