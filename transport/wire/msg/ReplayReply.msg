# The replayer's answer to a ReplayControl query (omnisurf/<robot>/replay/control).

# The seq of the ReplayControl answered.
uint64 seq
# The request was valid and took effect.
bool accepted
# Why not, when refused; empty otherwise.
string reason
# The replay's status after the request.
omnisurf_msgs/ReplayStatus status
