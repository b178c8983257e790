"""Suite-wide set-up.

Tests that interrupt a child process (a session, a bag writer) with SIGINT need the child to take SIGINT as
Ctrl-C. A child inherits an *ignored* SIGINT (a test runner started in the background by a non-interactive
shell has it ignored, and Python then keeps it ignored), but not a handler: with a handler installed here,
every child starts with the default disposition and Python turns SIGINT into KeyboardInterrupt, as in a
terminal. (Seen in a fresh-clone CI run started with ``nohup ... &``: three SIGINT tests hung.)
"""

from __future__ import annotations

import signal

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
