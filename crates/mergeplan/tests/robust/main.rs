//! Bad input, degenerate numerics and interrupted runs (ROBUSTNESS.md): the command line
//! through the built binary (`cli`), configuration files (`config`), the fuzz targets' cores
//! as properties (`fuzz_props`), trials that fail at run time (`failing`), SIGKILL and resume (`kill`) and edge-case numbers
//! (`numerics`). One test binary for the group.

mod config;
mod fuzz_props;
mod numerics;
