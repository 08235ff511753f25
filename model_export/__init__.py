"""model_export layer (see DESIGN.md section 2)."""
