# Messages that the nodes of one process published, serialized (CDR), for a recorder in another process:
# one write for a pass of the process's intra-process delivery instead of one per message. The recorder
# knows each topic's type from the graph.
string[] topics       # the topic of each message
uint32[] ends         # where each message ends in data (bytes); message i is data[ends[i-1]:ends[i]]
uint8[] data          # the messages, one after another
