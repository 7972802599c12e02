"""``--tiny``, every example's run of seconds: the same script end to end (training, the fault,
the evaluation, the files it writes) at the smallest budget that still runs every part. The tests
run each example this way, so a tiny run is what CI checks; the numbers it prints mean nothing.

Options given beside ``--tiny`` still apply (``--tiny --seed 3``).
"""

from __future__ import annotations

import argparse


def _as_option(name: str, value) -> str:
    flag = "--" + name.replace("_", "-")
    if value is True:
        return flag
    if isinstance(value, (list, tuple)):
        return " ".join([flag, *map(str, value)])
    return f"{flag} {value}"


def add_tiny(parser: argparse.ArgumentParser, **settings) -> None:
    """Give ``parser`` a ``--tiny`` flag that sets ``settings`` (option dest -> value) as the
    defaults; its help lists them."""
    unknown = sorted(set(settings) - {a.dest for a in parser._actions})
    if unknown:
        raise ValueError(f"--tiny sets options the parser lacks: {unknown}")
    text = " ".join(_as_option(k, v) for k, v in settings.items())
    parser.add_argument("--tiny", action="store_true",
                        help=f"a run of seconds through every part of the script: {text} (options given still apply)")
    parser.tiny_settings = dict(settings)


def parse(parser: argparse.ArgumentParser, argv=None) -> argparse.Namespace:
    """``parser.parse_args(argv)``, with the ``--tiny`` settings as defaults when it is given."""
    args = parser.parse_args(argv)
    if not args.tiny:
        return args
    before = {k: parser.get_default(k) for k in parser.tiny_settings}
    parser.set_defaults(**parser.tiny_settings)
    try:
        return parser.parse_args(argv)
    finally:  # the parser is left as it was
        parser.set_defaults(**before)
