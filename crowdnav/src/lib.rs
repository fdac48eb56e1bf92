//! The CrowdNav benchmark environment, ORCA, and metrics.
