"""``python -m cosim_sweep FILE ...``: the same as ``cosim sweep FILE ...``.

The working directory is already off ``sys.path`` here: the ``cosim`` package drops it when it is
first imported under ``python -m cosim...`` (:func:`cosim.plugins.drop_working_directory`)."""
import sys

from .cli import main

sys.exit(main())
