"""sitl: a MAVLink software-in-the-loop quadrotor emulator (PX4-flavoured) with per-motor
effectiveness faults Lambda = diag(lambda_1..4)."""
__version__ = "0.1.0"

#: SIGINT/SIGTERM received before `sitl run`'s event loop took them over (see
#: `catch_early_signals`); here, in the package itself, to be installed within
#: milliseconds of the interpreter's start.
EARLY_SIGNALS: list = []


def catch_early_signals() -> None:
    """Note SIGINT/SIGTERM from now on (``python -m sitl run`` calls this first): a
    signal during start-up then stops the run cleanly once its loop runs, instead of
    killing it half-started (exit -15) or raising KeyboardInterrupt mid-import."""
    import signal

    def note(sig, _frame):
        EARLY_SIGNALS.append(sig)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, note)
