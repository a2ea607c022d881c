		<contact name="$name" type="tied-elastic" surface_pair="$surface_pair">
			<laugon>$laugon</laugon>
			<tolerance$tolerance_lc>$tolerance</tolerance>
			<gaptol>-1</gaptol>
			<penalty>$penalty</penalty>
			<auto_penalty>$auto_penalty</auto_penalty>
			<update_penalty>0</update_penalty>
			<two_pass>0</two_pass>
			<knmult>1</knmult>
			<search_tol>$search_tolerance</search_tol>
			<symmetric_stiffness>$contact_symmetric</symmetric_stiffness>
			<search_radius>$search_radius</search_radius>
			<minaug>$minaug</minaug>
			<maxaug>$maxaug</maxaug>
		</contact>
