"""``import guidepipe`` registers ``guidepipe/GuideLeash-v0`` with gymnasium without importing gymnasium.

Importing gymnasium (numpy with it) took the first 0.2 s of every ``guidepipe STAGE``, before the CLI's
Ctrl-C handling is in force, so a Ctrl-C then showed a traceback. The id is registered when gymnasium
is imported instead: at once if it already is, else by an import hook that lets gymnasium's own import
run and then registers. gymnasium 1.x has no plugin entry points that would do this for us.
"""

from __future__ import annotations

import sys
import warnings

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


class _RegisteringLoader:
    """gymnasium's own loader, which registers ``ENV_ID`` once gymnasium's import has run. A wrapper,
    not a patch: a loader may serve other modules too (a frozen or zip importer)."""

    def __init__(self, loader, finder: RegisterOnImport) -> None:
        self._loader, self._finder = loader, finder

    def __getattr__(self, name: str):
        return getattr(self._loader, name)

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        try:
            register(module)
        except Exception as error:  # never fail gymnasium's import over our registration
            warnings.warn(f"guidepipe could not register {ENV_ID} with gymnasium: {error}", stacklevel=2)
        if self._finder in sys.meta_path:
            sys.meta_path.remove(self._finder)


class RegisterOnImport:
    """A meta-path finder for gymnasium alone: the other finders find it, and its loader registers
    ``ENV_ID`` once gymnasium's import has run. It stays until then (an import cut short by Ctrl-C
    registers on the next one)."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)  # finders with only find_module have none
            spec = None if finder is self or find is None else find(name, path, target)
            if spec is not None:
                break
        else:
            return None
        if spec.loader is not None and hasattr(spec.loader, "exec_module"):
            spec.loader = _RegisteringLoader(spec.loader, self)
        return spec


def register_when_imported() -> None:
    gymnasium = sys.modules.get("gymnasium")
    if gymnasium is not None and hasattr(gymnasium, "register"):  # imported, and not half-way
        register(gymnasium)
    elif not any(type(f).__name__ == RegisterOnImport.__name__ for f in sys.meta_path):  # once
        sys.meta_path.insert(0, RegisterOnImport())
