import argparse
import json

from lfdkit.cli import walk as walk_cli


def _parser():
    p = argparse.ArgumentParser(prog="lfdkit")
    walk_cli.add_parser(p.add_subparsers(dest="command"))
    return p


def test_walk_learn_and_play_commands(tmp_path, capsys):
    out = tmp_path / "run"
    args = _parser().parse_args(["walk", "learn", "--clip", "turn_left0", "--out", str(out), "--episodes", "2", "--episode-s", "2", "--no-figures"])
    assert args.func(args) == 0
    meta = json.loads((out / "summary.json").read_text())
    assert meta["clip"] == "turn_left0" and meta["episodes"] == 2 and set(meta["unmapped_joints"]) == {"chest", "neck"}
    args = _parser().parse_args(["walk", "play", str(out), "--duration", "1"])
    assert args.func(args) == 0
    assert "played" in capsys.readouterr().out
