"""The looks a generated scene draws from: colours typical of each material and class, of
tables, and each material's finish and texture.

A palette is what such an object tends to look like (softwood browns, can greys, mug
whites); a scene decides how often an object takes its own material's palette and how
often another's (`colour_follows`), which is what makes colour a clue or a trap.
"""

from __future__ import annotations

MATERIAL_COLOURS: dict[str, tuple[str, ...]] = {
    "wood": ("#c9a06a", "#a87b4f", "#8a5a36", "#d8b98a"),
    "metal": ("#a7abb0", "#8d9399", "#c4c7cb", "#6f757c"),
    "plastic": ("#2f6fd0", "#d04a3a", "#3fa35a", "#e0c23a", "#f2f2f2"),
    "ceramic": ("#f2f2ee", "#e8dccb", "#9fb7c9", "#c96f5a"),
    "cardboard": ("#a8814f", "#b8956a", "#9a7a55"),
    "wool": ("#8b2d3a", "#3b4f7a", "#6b6b6b", "#c9b38f"),
    "cotton": ("#8b2d3a", "#e8e4da", "#5b8bb5", "#d9a0a8"),
    "synthetic": ("#2c3e70", "#1f1f24", "#d9c27a", "#8cbf73", "#6fa3c8"),
}

#: (specular lo, hi) of each material's finish: brushed metal and glazed ceramic shine,
#: wood and cardboard hardly.
MATERIAL_SPECULAR: dict[str, tuple[float, float]] = {
    "wood": (0.05, 0.2), "metal": (0.75, 0.95), "plastic": (0.3, 0.6),
    "ceramic": (0.6, 0.85), "cardboard": (0.02, 0.1), "wool": (0.02, 0.08),
    "cotton": (0.05, 0.12), "synthetic": (0.1, 0.3),
}

#: (texture kind, chance, pattern scale in m) a material's surface may carry.
MATERIAL_TEXTURE: dict[str, tuple[str, float, float]] = {
    "wood": ("stripes", 0.6, 0.008), "cardboard": ("noise", 0.3, 0.01),
    "plastic": ("checker", 0.1, 0.02), "wool": ("stripes", 0.25, 0.03),
    "cotton": ("checker", 0.25, 0.03), "synthetic": ("stripes", 0.35, 0.03),
}

#: Effective density (kg/m^3) of an object of the material's outline: hollow things (cans,
#: tubs, mugs, boxes) weigh far less than their solid volume would.
MATERIAL_DENSITY: dict[str, float] = {
    "wood": 550.0, "metal": 900.0, "plastic": 250.0, "ceramic": 700.0, "cardboard": 80.0,
    "synthetic": 40.0,
}

#: Sliding friction (centre, spread) against a laminate table.
MATERIAL_FRICTION: dict[str, tuple[float, float]] = {
    "wood": (0.45, 0.08), "metal": (0.35, 0.06), "plastic": (0.4, 0.08),
    "ceramic": (0.5, 0.08), "cardboard": (0.55, 0.08), "synthetic": (0.6, 0.1),
    "wool": (0.8, 0.08), "cotton": (0.7, 0.08),
}

#: Rigidity classes' looks: foam and sponge colours, and hard goods'.
CLASS_COLOURS: dict[str, tuple[str, ...]] = {
    "soft": ("#d9c27a", "#e8e070", "#f0a0b0", "#8cbf73"),
    "rigid": ("#6fa3c8", "#a7abb0", "#c9a06a", "#d04a3a"),
}

TABLE_COLOURS = ("#c9c9c4", "#b5b2aa", "#d8d4c8", "#a88f70", "#8f8a84", "#e2e0da")
