"""The command-line pipelines: ``python -m pipelines.NAME``.

Under ``-m`` (``sys.argv[0]`` is ``-m`` while Python looks for the module), a tracked pipeline starts its
tracking agent here, before the module's own imports: MLflow's import overlaps them (spap.tracking.warm).
"""

import sys

if sys.argv[:1] == ["-m"]:
    from spap.tracking.warm import warm_start_for_command

    warm_start_for_command(sys.orig_argv)
