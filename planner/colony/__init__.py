"""colony."""
