"""``lfdkit bench lasa``: which rows ran with their library defaults."""

import argparse

from lfdkit.bench import lasa


def _parse(argv):
    p = argparse.ArgumentParser()
    lasa.add_arguments(p)
    return p.parse_args(argv)


def test_defaults_and_non_default_options_are_told_apart():
    fixed = lasa.FIXED_SETTINGS
    assert fixed["cldmp"] and fixed["dmp"] and "seds" not in fixed and "lpvds" not in fixed
    args = _parse([])
    assert all(lasa.non_default_options(args, m) == fixed.get(m, []) for m in lasa.METHODS)
    # protocol options change no model
    args = _parse(["--shapes", "Angle", "--repetitions", "2", "--n-starts", "10", "--jobs", "2"])
    assert all(lasa.non_default_options(args, m) == fixed.get(m, []) for m in lasa.METHODS)
    # a model option is reported for the methods that take it, never for those that run on defaults only
    args = _parse(["--max-components", "5"])
    assert lasa.non_default_options(args, "seds") == ["--max-components 5"]
    assert all(lasa.non_default_options(args, m) == fixed.get(m, []) for m in lasa.DEFAULTS_ONLY)
