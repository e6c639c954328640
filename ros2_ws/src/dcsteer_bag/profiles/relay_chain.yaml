description: three relays in a chain (/chain/in -> a -> b -> /chain/out); a smoke test of the launcher
on_node_exit: stop
nodes:
  - name: relay_a
    package: dcsteer_bag
    executable: topic_relay
    parameters: [package://dcsteer_bag/config/relay_chain.yaml]
  - name: relay_b
    package: dcsteer_bag
    executable: topic_relay
    parameters: [package://dcsteer_bag/config/relay_chain.yaml]
  - name: relay_c
    package: dcsteer_bag
    executable: topic_relay
    parameters: [package://dcsteer_bag/config/relay_chain.yaml]
