relay_a:
  ros__parameters:
    routes: ["std_msgs/msg/String /chain/in /chain/a"]
    depth: 10
relay_b:
  ros__parameters:
    routes: ["std_msgs/msg/String /chain/a /chain/b"]
    depth: 10
relay_c:
  ros__parameters:
    routes: ["std_msgs/msg/String /chain/b /chain/out"]
    depth: 10
