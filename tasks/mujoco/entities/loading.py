"""Loading the models' MJCF for the composer entities.

The models ship with their own ``<freejoint name="root"/>`` so that each scene.xml can drop them anywhere.
The entities remove that joint and the attachment frame gets a free joint instead (``Arena.add_free_entity``),
as dm_control's own arenas do, so that ``get_pose``/``set_pose`` work on every movable entity.
"""

from __future__ import annotations

from pathlib import Path

from dm_control import mjcf

import models
from sqkf.errors import ConfigError

__all__ = ["load_model", "remove_root_freejoint"]


def load_model(name: str, xml_path: str | Path | None = None) -> mjcf.RootElement:
    """Load the MJCF of model ``name`` (one of ``models.MODEL_NAMES``), or of ``xml_path`` if given.

    Raises:
        ConfigError: the name is unknown, the file does not exist or does not parse.
    """
    if xml_path is None:
        try:
            xml_path = models.model_path(name)
        except KeyError as e:
            raise ConfigError(str(e)) from None
    path = Path(xml_path)
    if not path.is_file():
        raise ConfigError(
            f"model file for {name!r} not found: {str(path)!r}; expected an existing MJCF file "
            f"(default: models/{Path(models.model_path(name)).relative_to(models.MODELS_DIR)})"
        )
    try:
        return mjcf.from_path(str(path))
    except Exception as e:  # noqa: BLE001 - mjcf raises several unrelated types for a broken file
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"cannot load model {name!r} from {str(path)!r}: {first}") from None



def remove_root_freejoint(root: mjcf.RootElement) -> None:
    joint = root.find("joint", "root")
    if joint is not None:
        joint.remove()

