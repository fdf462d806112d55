"""Tools for testing myodrive's readers: deterministic file mutations and a fuzz runner."""
