"""Hydra imports every module under ``hydra_plugins`` when it starts, in any Hydra app of this
environment. Importing this one registers guidepipe's typed schema and its ``${pid:}`` and
``${path:}`` resolvers, so ``conf/`` composes with Hydra's own API (``initialize_config_dir`` +
``compose``, or an app's ``@hydra.main``) without importing guidepipe first; the guidepipe CLI
registers them itself. It adds nothing to the search path.
"""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from guidepipe.config import register_configs

register_configs()


class GuidepipeSchema(SearchPathPlugin):
    """Present so Hydra lists the plugin; the registration above is its work."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        pass
