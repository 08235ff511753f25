"""service layer (see DESIGN.md section 2)."""
