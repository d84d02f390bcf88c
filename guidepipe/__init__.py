"""guidepipe: learn guide robots for blind people from offline two-person games."""

__version__ = "0.1.0"


def _register_gymnasium_env() -> None:
    """Make ``gymnasium.make("guidepipe/GuideLeash-v0")`` work after ``import guidepipe``, whether
    gymnasium is imported before or after. It is not imported here: that made every command's first
    0.2 s one where Ctrl-C showed a traceback (guidepipe/env/gym_registration.py)."""
    from guidepipe.env.gym_registration import register_when_imported

    register_when_imported()


_register_gymnasium_env()
