"""Test-only Krita plugin: runs the GUI test's commands inside the real Krita.

The test writes ``cmd-N.json`` (``{"code": ...}``) into ``$POSECORE_GUI_DIR``; a timer on
Krita's main thread runs the code (a persistent namespace; the code sets ``result``) and
writes ``reply-N.json`` (``{"ok", "result" | "error"}``).  Mouse and keyboard come from
xdotool, outside; this only looks at what Krita has and does what a user's file dialogs would.
"""
import json
import os
import traceback

from krita import Extension, Krita

DIR = os.environ.get("POSECORE_GUI_DIR")


class Driver(Extension):
    def __init__(self, parent):
        super().__init__(parent)
        self.ns = {"Krita": Krita, "__name__": "posecore_gui_driver.ns"}
        self.seen = set()

    def setup(self):
        if not DIR:
            return
        from PyQt5.QtCore import QTimer
        self.timer = QTimer()
        self.timer.setInterval(50)
        self.timer.timeout.connect(self.poll)
        self.timer.start()
        with open(os.path.join(DIR, "started"), "w") as f:
            f.write(str(os.getpid()))

    def createActions(self, window):
        pass

    def poll(self):
        for name in sorted(os.listdir(DIR)):
            if not (name.startswith("cmd-") and name.endswith(".json")) or name in self.seen:
                continue
            self.seen.add(name)
            n = name[4:-5]
            try:
                with open(os.path.join(DIR, name)) as f:
                    code = json.load(f)["code"]
                self.ns["result"] = None
                exec(code, self.ns)
                reply = {"ok": True, "result": self.ns.get("result")}
            except BaseException:
                reply = {"ok": False, "error": traceback.format_exc()}
            tmp = os.path.join(DIR, f"reply-{n}.tmp")
            with open(tmp, "w") as f:
                json.dump(reply, f, default=str)
            os.replace(tmp, os.path.join(DIR, f"reply-{n}.json"))


Krita.instance().addExtension(Driver(Krita.instance()))
