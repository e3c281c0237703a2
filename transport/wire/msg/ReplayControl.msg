# A request to a running replay (`omnisurf replay`). Console -> replayer as a query on
# omnisurf/<robot>/replay/control; the replayer answers with a ReplayReply. Not a robot command:
# it moves the replay's clock only.

string PLAY=play
string PAUSE=pause
string SPEED=speed
string SEEK=seek
string STATUS=status

# header.stamp: the sender's monotonic clock when sent [s, ns].
std_msgs/Header header
# Increasing per sender; the reply echoes it.
uint64 seq
# One of the constants above (status: change nothing, answer the status).
string action
# speed: the time scale, in [0.05, 20] (2: twice as fast); seek: the position to jump to, from
# the recording's first message [s], clipped to [0, duration]; otherwise unused (0).
float64 value
# The sending console's id, at most 64 characters.
string console_id
