"""The rear-axle fail-safe supervisor (chapter 6)."""
