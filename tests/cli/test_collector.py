"""One heli run pauses the cyclic garbage collector (cli/collector.py); a sweep keeps it."""

import gc

from heli_cli.cli import collector


def test_paused_turns_the_collector_off_inside_and_back_on_after():
    assert gc.isenabled()
    with collector.paused():
        assert not gc.isenabled()
    assert gc.isenabled()


def test_not_paused_for_a_sweep_and_left_off_when_it_was_off():
    with collector.paused(False):
        assert gc.isenabled()
    gc.disable()
    try:
        with collector.paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_one_run_keeps_the_collector_paused_a_sweep_and_other_commands_resume_it(monkeypatch, tmp_path):
    import sys

    from heli_cli.cli import app

    seen = []

    def stop(*args, **kwargs):
        seen.append(gc.isenabled())
        raise SystemExit(0)

    monkeypatch.setattr("heli_cli.launch.run.prepare", stop)
    monkeypatch.setattr("heli_cli.tables.listing.run_rows", stop, raising=False)
    monkeypatch.chdir(tmp_path)
    for argv in (["heli", "run", "case=1"], ["heli", "run", "-m", "case=1,2"]):
        monkeypatch.setattr(sys, "argv", argv)
        try:
            app.main()
        except SystemExit:
            pass
        assert gc.isenabled()  # as it was before main
    assert seen == [False, True]
    monkeypatch.setattr(sys, "argv", ["heli", "version"])
    with_collector = []
    monkeypatch.setattr("heli_cli.cli.version.typer.echo", lambda *a, **k: with_collector.append(gc.isenabled()))
    try:
        app.main()
    except SystemExit:
        pass
    assert with_collector and all(with_collector)  # a command other than heli run: the collector on
