# Paper scene 2: a pile of laundry where colour does NOT follow material. The wool and the
# cotton sheets share one colour; the synthetic one is striped in two colours, one of them
# the same as the others'. The sheets are dropped from different heights and offsets and
# settle into an overlapping pile once, when the scene is built (then cached); the one
# dropped from highest (the synthetic) lies on top.
name: laundry-pile
description: Three overlapping cloths (wool, cotton, synthetic) whose colours do not follow material.

table:
  appearance: {color: "#c9c9c4"}

properties:
  material:
    kind: categorical
    source: material
    classes: [table, wood, metal, plastic, ceramic, cardboard, wool, cotton, synthetic]

objects:
  - name: wool-jumper
    material: wool
    shape: {kind: cloth, size: [0.30, 0.30], grid: [12, 12], thickness: 0.004}
    pose: {position: [0.50, -0.05, 0.04], euler_deg: [4, 0, 0]}
    appearance: {color: "#8b2d3a", specular: 0.05}     # burgundy
    physics: {mass_kg: 0.08, friction: 0.8}

  - name: cotton-shirt
    material: cotton
    shape: {kind: cloth, size: [0.30, 0.26], grid: [12, 12], thickness: 0.003}
    pose: {position: [0.56, 0.04, 0.08], euler_deg: [0, -5, 20]}
    appearance: {color: "#8b2d3a", specular: 0.1}      # the same burgundy as the wool
    physics: {mass_kg: 0.06, friction: 0.7}

  - name: synthetic-fleece
    material: synthetic
    shape: {kind: cloth, size: [0.28, 0.28], grid: [12, 12], thickness: 0.004}
    pose: {position: [0.46, 0.06, 0.12], euler_deg: [-3, 4, -15]}
    appearance:
      color: "#2c3e70"                                 # navy with burgundy stripes
      texture: {kind: stripes, color2: "#8b2d3a", scale: 0.03}
      specular: 0.1
    physics: {mass_kg: 0.05, friction: 0.7}

views:
  - position: [0.5, -0.35, 0.55]
  - position: [0.5, 0.35, 0.55]
  - position: [0.2, 0.0, 0.6]
