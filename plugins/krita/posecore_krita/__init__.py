"""posecore's "Pose" docker for Krita 5 (any build: Krita's own Python 3.8+).

Krita imports this package at start-up (``pykrita/posecore_krita``); it registers the docker.
Nothing here imports numpy or posecore: the engine runs in posecore's own environment as a
worker process (:mod:`.service`), pixels travel through shared memory, and the docker shows in
plain words why when the worker cannot start.
"""
DOCKER_ID = "posecore_pose_docker"


def _register():
    from krita import DockWidgetFactory, DockWidgetFactoryBase, Krita
    from .docker import make_docker_class
    Krita.instance().addDockWidgetFactory(
        DockWidgetFactory(DOCKER_ID, DockWidgetFactoryBase.DockRight, make_docker_class()))


try:
    import krita as _krita  # noqa: F401  (present only inside Krita)
except ImportError:
    _krita = None

if _krita is not None and hasattr(_krita, "DockWidgetFactory"):
    try:
        _register()
    except Exception as _exc:  # never break Krita's start-up
        import sys
        print(f"posecore: the Pose docker could not be registered: {_exc}", file=sys.stderr)
