"""``python -m posecore.service``: run the worker on stdin / stdout (see :mod:`posecore.service`)."""
import sys

from .worker import main

sys.exit(main())
