"""Controllers, training and benchmark entry points for qcar (the ``qcar`` command)."""
