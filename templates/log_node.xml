			<node_data data="ux;uy;uz;Rx;Ry;Rz" file="$file" node_set="$node_set" delim=","/>
