"""``import guidepipe`` registers ``guidepipe/GuideLeash-v0`` with gymnasium without importing gymnasium.

Importing gymnasium (numpy with it) took the first 0.2 s of every ``guidepipe STAGE``, before the CLI's
Ctrl-C handling is in force, so a Ctrl-C then showed a traceback. The id is registered when gymnasium
is imported instead: at once if it already is, else by an import hook that lets gymnasium's own import
run and then registers. gymnasium 1.x has no plugin entry points that would do this for us.
"""

from __future__ import annotations

import sys

ENV_ID = "guidepipe/GuideLeash-v0"


def register(gymnasium) -> None:
    """Register ``ENV_ID`` by entry-point string (the env loads on ``make``), with the batched
    ``GuideLeashVectorEnv`` as its vector entry point."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="guidepipe.env.gym:GuideLeashEnv",
            vector_entry_point="guidepipe.env.gym_vector:GuideLeashVectorEnv",
        )


class RegisterOnImport:
    """A meta-path finder for gymnasium alone: the other finders find it, and its loader registers
    ``ENV_ID`` once gymnasium's import has run. It stays until then (an import cut short by Ctrl-C
    registers on the next one)."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        spec = next(
            filter(None, (f.find_spec(name, path, target) for f in sys.meta_path if f is not self)), None
        )
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            run_import = spec.loader.exec_module  # the loader is this spec's own

            def import_then_register(module) -> None:
                run_import(module)
                register(module)
                if self in sys.meta_path:
                    sys.meta_path.remove(self)

            spec.loader.exec_module = import_then_register
        return spec


def register_when_imported() -> None:
    gymnasium = sys.modules.get("gymnasium")
    if gymnasium is not None and hasattr(gymnasium, "register"):  # imported, and not half-way
        register(gymnasium)
    elif not any(type(f).__name__ == RegisterOnImport.__name__ for f in sys.meta_path):  # once
        sys.meta_path.insert(0, RegisterOnImport())
