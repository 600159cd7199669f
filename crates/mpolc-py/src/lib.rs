//! Python bindings of `mpolc-core`; filled in by the Python issue.
