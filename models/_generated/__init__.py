"""Generated equations of motion (models/codegen.py)."""
