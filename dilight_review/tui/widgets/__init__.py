"""The reviewer's widgets: the layer tree, the match table, the braille preview."""
