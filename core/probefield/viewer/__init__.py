"""The browser viewer of a run (`probefield run --viewer`, `probefield view RUN_DIR`).

What is shown is built here without viser (`arm_shapes`, `map_layers`, `readings`,
`snapshots`); only `viser_scene` talks to the browser, and imports viser when a viewer is
asked for (the `viewer` extra).
"""
