"""The correspondence and inbetweening engine: headless, no terminal UI imports
(``docs/architecture.md``: its stages, modules and what may import what)."""
