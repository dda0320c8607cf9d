#pragma once
// Help texts of the training flags that `raygate train` and `raygate dagger` share word for word.

namespace raygate::app {

inline constexpr const char* kFrameInstructionsHelp =
    "Instructions shown per training state: the state's own (or --relabel's) and up to N-1 more of the "
    "training instructions that pick out one object of its scene, with the oracle's action towards it; "
    "the convolutions run once per state (1: one)";

inline constexpr const char* kRelabelDrawHelp =
    "How --relabel's and --frame-instructions' choices are drawn: instruction (uniformly among the state's "
    "instructions) | object (an object of the scene first, then one of its instructions; a frame's choices "
    "spread over its objects)";

inline constexpr const char* kRelabelHelp =
    "Share of training states shown, per epoch, with another training instruction that picks out one "
    "object of the scene, labelled with the oracle's action towards that object (0: none)";

}  // namespace raygate::app
