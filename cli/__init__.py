"""The ``town-gym`` command line: algorithm registry, the paper's training/evaluation protocol, reports."""
