"""``die_with_pool_parent`` in a process where another thread is still importing ``multiprocessing``."""

import subprocess
import sys
import textwrap

from paths import ROOT

#: Thread A's import of multiprocessing is held midway (its module in sys.modules, half initialised); thread B
#: calls die_with_pool_parent then. B must wait for the import, not read the half-made module.
SCRIPT = textwrap.dedent("""
    import importlib.abc, importlib.machinery, sys, threading, time

    gate, entered = threading.Event(), threading.Event()
    real = importlib.machinery.PathFinder.find_spec("multiprocessing")

    class HeldLoader(importlib.abc.Loader):
        def create_module(self, spec):
            return None
        def exec_module(self, module):
            entered.set()
            gate.wait(30)
            real.loader.exec_module(module)

    class Finder(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name != "multiprocessing":
                return None
            sys.meta_path.remove(self)
            spec = importlib.machinery.ModuleSpec(name, HeldLoader(), origin=real.origin, is_package=True)
            spec.submodule_search_locations = real.submodule_search_locations
            return spec

    from heli_cli.sinks.parent_death import die_with_pool_parent

    sys.meta_path.insert(0, Finder())
    importer = threading.Thread(target=lambda: __import__("multiprocessing"))
    importer.start()
    assert entered.wait(30), "the import never started"
    errors = []

    def call():
        try:
            die_with_pool_parent()
        except Exception as exc:
            errors.append(repr(exc))

    caller = threading.Thread(target=call)
    caller.start()
    deadline = time.monotonic() + 30
    while caller.is_alive() and time.monotonic() < deadline:  # until it fails, or waits on the import's lock
        frame = sys._current_frames().get(caller.ident)
        names = set()
        while frame is not None:
            names.add(frame.f_code.co_name)
            frame = frame.f_back
        if "_lock_unlock_module" in names or "_find_and_load" in names:
            break
        time.sleep(0.001)
    gate.set()
    importer.join(30)
    caller.join(30)
    assert not caller.is_alive(), "die_with_pool_parent never returned"
    print("errors:", errors)
""")


def test_a_pool_initializer_waits_for_another_threads_import_of_multiprocessing():
    done = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "errors: []", done.stdout
