"""The ``plantorv`` command line: the only place where layers are wired together."""
