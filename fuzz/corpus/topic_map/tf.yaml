ego: {pose: /tf, parent: map, child: base_link}
