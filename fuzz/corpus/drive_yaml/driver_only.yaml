driver: bob
