"""Peer navigators: scan matchers that are not ours, run by the harness as estimate-only peers.

`kiss_icp_nav` (KISS-ICP) and `gicp_nav` (small_gicp GICP, frame to keyframe) share a SCIP 2.0
client (`scip_client`), the MAVLink output (`mavlink_out`) and the run loop (`common`).
"""
