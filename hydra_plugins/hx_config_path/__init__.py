"""hx's search path plugin: the config directories ``HX_CONFIG_PATH`` names are searched by every hx
command (``hx-run``, ``hx.api``'s compose) after hx's own ``conf/``, so that a user's options need no
``hydra.searchpath=`` on each command line (:mod:`hx.core.searchpath`, docs/architecture.md). Hydra's
plugin scan imports the ``hydra_plugins`` namespace in any Hydra app: the directories are added only
where hx's config tree is the primary config."""
from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from hx.core import searchpath


class HxConfigPath(SearchPathPlugin):
    """Appends ``file://DIR`` for each directory of ``HX_CONFIG_PATH`` to an hx app's search path."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        dirs = searchpath.from_environment()
        if not dirs or not any(searchpath.is_hx_conf(e.path) for e in search_path.get_path()):
            return
        for directory in dirs:
            search_path.append(provider=searchpath.PROVIDER, path=f"file://{directory}")
