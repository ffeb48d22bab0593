"""The error a command-line tool raises for a mistake of its user.

It lives on the ground floor so that every package's command modules (hand_bag's `hand
bag`, hand_bringup's `hand run`, `hand launch`, ...) raise the same type without
importing the `hand` command that reports it: `hand` prints ``hand: error: <message>``
and exits 2.
"""

from __future__ import annotations


class UsageError(Exception):
    """The user got something wrong; `hand` prints ``hand: error: <message>`` and exits 2."""
