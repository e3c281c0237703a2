# Where a replay (`omnisurf replay`) is. Replayer -> consoles on omnisurf/<robot>/replay/status,
# 5 Hz and after every change; a console that receives it knows that the state it sees is a
# recording, not a robot.

# header.stamp: the replayer's monotonic clock [s, ns].
std_msgs/Header header
# The recording's file name (without its folder).
string file_name
# Position in the recording, from its first message [s].
float64 position
# Length of the recording, first to last message [s].
float64 duration
# Time scale (2: twice as fast).
float64 speed
# True while paused (nothing is published).
bool paused
# True once the last message was published (a seek plays on from the new position).
bool ended
