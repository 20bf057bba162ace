// The control API's playback capability (/api/playback/...): one transport for every
// playback tracker of the running hub (bvh, azure-kinect-json, take), over Hub::tracker_command.
//
// A playback tracker is one whose info() has a "playback" object (position_s, duration_s,
// range_s, paused, ended, speed, loop); the commands it takes are pause, resume, seek
// {"time": s}, speed {"value": x} and loop {"value": bool}. Requests without "tracker" act
// on all of them, so the trackers of one take (or a take and a reference BVH) move together.
#pragma once

#include "hub/hub.hpp"
#include "server/api.hpp"

namespace mh::app {

// GET "" -> {"trackers": [{"id", "name", "type", "state", "playback"}]};
// POST play | pause | seek {"time"|"fraction"} | loop {"loop"} | speed {"speed"}, each with
// an optional "tracker" id. Errors: 400 (key named), 404 (no such / not a playback tracker),
// 409 (no playback tracker at all, or a tracker with no instance). Times in seconds of the
// source's own timeline. Thread-safety: the handler may be called from any thread (its
// requests are serialised); `hub` must outlive it.
server::CapabilityHandler playback_capability(hub::Hub& hub);

}  // namespace mh::app
