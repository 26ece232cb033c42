//! The command line, declared with clap's derive API.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Localise a robot on a qualitative map of occlusions (Santos et al., JETAI 2016).
#[derive(Debug, Parser)]
#[command(name = "pqs", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inspect a map: its regions, relations seen from points, point location, a picture.
    #[command(subcommand)]
    Map(MapCommand),
    /// Run the built-in demo on the embedded three-box map.
    Demo(DemoArgs),
}

/// `pqs map …`.
#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Landmarks, lines of sight and derived regions with their rules.
    Info(InfoArgs),
    /// The relations of every pair of landmarks seen from points.
    Observe(PointsArgs),
    /// The region each point lies in.
    Locate(PointsArgs),
    /// Draw the map as SVG: footprints, lines of sight, regions.
    Render(RenderArgs),
}

/// Options shared by the map subcommands.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// The map file (TOML).
    pub map: PathBuf,
    /// Sampling resolution of region derivation, m.
    #[arg(long, default_value_t = 0.05)]
    pub resolution: f64,
}

/// `pqs map info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `pqs map observe` and `pqs map locate`.
#[derive(Debug, Args)]
pub struct PointsArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// A viewpoint `X,Y` in metres (world frame); repeat for more. Negative values are fine:
    /// `--at -2.5,3`.
    #[arg(long = "at", value_name = "X,Y", required = true, allow_hyphen_values = true, value_parser = parse_point)]
    pub at: Vec<[f64; 2]>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `pqs map render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    /// The map.
    pub map: MapArgs,
    /// Output SVG file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Pixels per metre.
    #[arg(long, default_value_t = 60.0)]
    pub scale: f64,
    /// Print a JSON summary of what was written.
    #[arg(long)]
    pub json: bool,
}

/// `pqs demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y, got \"{s}\""))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("\"{t}\" is not a finite number"))
    };
    Ok([num(x)?, num(y)?])
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn negative_points_parse() {
        assert_eq!(parse_point("-2.5,3"), Ok([-2.5, 3.0]));
        assert!(parse_point("nan,1").is_err());
        assert!(parse_point("1;2").is_err());
    }
}
