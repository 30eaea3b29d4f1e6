"""What the field's renders become: per-view maps, the table model, sharpened maps."""
