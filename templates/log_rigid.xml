			<rigid_body_data data="Fx;Fy;Fz;x;y;z" file="$file" delim=",">$ids</rigid_body_data>
