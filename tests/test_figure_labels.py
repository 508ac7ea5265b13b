"""The plan figures' labels: white text in a black halo that hugs it (no stray letters)."""

from __future__ import annotations

import numpy as np
import pytest

from hopsim.planning.figures import _label

TEXTS = ["normal: flat area", "5.3 m, -9 deg, v=3.25 m/s", "selected landing position and its error ellipse"]


@pytest.mark.parametrize("size", [400, 800, 1600])
@pytest.mark.parametrize("text", TEXTS)
def test_halo_ends_where_the_text_ends(text: str, size: int) -> None:
    # A thicker outline drawn with putText advances every glyph by its stroke width, so its last letter
    # ends well right of the text's ("flat areaa"); the halo must end within 2 px of the text.
    img = _label(np.full((size, size, 3), 128, np.uint8), text)
    white = np.argwhere((img > 160).all(axis=2))
    dark = np.argwhere((img < 50).all(axis=2))
    assert len(white) and len(dark)
    assert dark[:, 1].max() <= white[:, 1].max() + 2
    assert dark[:, 1].min() >= white[:, 1].min() - 2
    changed = np.argwhere((img != 128).any(axis=2))
    assert changed[:, 1].max() <= white[:, 1].max() + 2  # nothing drawn beyond the label

