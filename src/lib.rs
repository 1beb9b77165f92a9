//! The `alfd` command line and its built-in plugin registry.
